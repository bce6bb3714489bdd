//! Result rows of verification cases: measured against expected with a stated check.

use serde::{Deserialize, Serialize};

/// How a measured value is compared with the expected one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Check {
    /// `|measured − expected| ≤ tolerance`.
    Within,
    /// `measured ≥ expected`.
    AtLeast,
    /// `measured ≤ expected`.
    AtMost,
    /// Reported for information only; not a pass/fail criterion (always `pass = true`). Used
    /// only where the issue asks for a number to be reported rather than required.
    Report,
}

impl Check {
    /// Short label for tables.
    pub fn label(self) -> &'static str {
        match self {
            Check::Within => "within",
            Check::AtLeast => "at_least",
            Check::AtMost => "at_most",
            Check::Report => "report",
        }
    }
}

/// One measured quantity of a verification case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Stable identifier, e.g. `shear_wave/x/nu=0.01/L=64`.
    pub id: String,
    /// Kernel that produced the number.
    pub kernel: String,
    /// What was measured, e.g. `nu_eff/nu`.
    pub quantity: String,
    /// The measured value (NaN if the run failed; a NaN never passes).
    pub measured: f64,
    /// The expected (analytic, literature or reference) value, or the bound.
    pub expected: f64,
    /// Comparison rule.
    pub check: Check,
    /// Tolerance for `within` (0 for the other checks).
    pub tolerance: f64,
    /// Whether the row passes.
    pub pass: bool,
}

impl Row {
    fn new(
        id: impl Into<String>,
        quantity: &str,
        measured: f64,
        expected: f64,
        check: Check,
        tolerance: f64,
    ) -> Self {
        let pass = match check {
            Check::Within => (measured - expected).abs() <= tolerance,
            Check::AtLeast => measured >= expected,
            Check::AtMost => measured <= expected,
            Check::Report => true,
        };
        Self {
            id: id.into(),
            kernel: String::new(),
            quantity: quantity.to_string(),
            measured,
            expected,
            check,
            tolerance,
            pass,
        }
    }

    /// `|measured − expected| ≤ tolerance`.
    pub fn within(
        id: impl Into<String>,
        quantity: &str,
        measured: f64,
        expected: f64,
        tolerance: f64,
    ) -> Self {
        Self::new(id, quantity, measured, expected, Check::Within, tolerance)
    }

    /// `measured ≥ bound`.
    pub fn at_least(id: impl Into<String>, quantity: &str, measured: f64, bound: f64) -> Self {
        Self::new(id, quantity, measured, bound, Check::AtLeast, 0.0)
    }

    /// `measured ≤ bound`.
    pub fn at_most(id: impl Into<String>, quantity: &str, measured: f64, bound: f64) -> Self {
        Self::new(id, quantity, measured, bound, Check::AtMost, 0.0)
    }

    /// A number reported for information, with the value it is usually compared with.
    pub fn report(id: impl Into<String>, quantity: &str, measured: f64, reference: f64) -> Self {
        Self::new(id, quantity, measured, reference, Check::Report, 0.0)
    }

    /// The same row attributed to `kernel`.
    pub fn with_kernel(mut self, kernel: &str) -> Self {
        self.kernel = kernel.to_string();
        self
    }
}

/// The JSON document written by `sedlbm verify --json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Report {
    /// Suite name (`quick` or `full`).
    pub suite: String,
    /// All rows, in the order they were produced.
    pub cases: Vec<Row>,
}

/// Formats a number compactly for the table (enough digits to see a 1e-4 difference).
pub fn format_number(v: f64) -> String {
    if v == 0.0 {
        "0".to_string()
    } else if !v.is_finite() {
        format!("{v}")
    } else if v.abs() >= 1e-3 && v.abs() < 1e5 {
        let s = format!("{v:.6}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.3e}")
    }
}

/// Header of the verification table.
pub fn table_header() -> String {
    format!(
        "{:<44} {:<10} {:<34} {:>12} {:>10} {:<8} {:>9} {:<4}",
        "case", "kernel", "quantity", "measured", "expected", "check", "tol", "pass"
    )
}

/// The tolerance column (`-` unless `within`) and the verdict (`ok`, `FAIL`, `info`).
fn tolerance_and_verdict(r: &Row) -> (String, &'static str) {
    let tol = if r.check == Check::Within {
        format_number(r.tolerance)
    } else {
        "-".to_string()
    };
    let verdict = match (r.check, r.pass) {
        (Check::Report, _) => "info",
        (_, true) => "ok",
        (_, false) => "FAIL",
    };
    (tol, verdict)
}

/// One row of the verification table.
pub fn table_row(r: &Row) -> String {
    let (tol, pass) = tolerance_and_verdict(r);
    format!(
        "{:<44} {:<10} {:<34} {:>12} {:>10} {:<8} {:>9} {:<4}",
        r.id,
        r.kernel,
        r.quantity,
        format_number(r.measured),
        format_number(r.expected),
        r.check.label(),
        tol,
        pass
    )
}

/// The rows as a markdown table (for the README).
pub fn markdown_table(rows: &[Row]) -> String {
    let mut out = String::from(
        "| case | kernel | quantity | measured | expected | check | tol | pass |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let (tol, pass) = tolerance_and_verdict(r);
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} | {} | {} |\n",
            r.id,
            r.kernel,
            r.quantity.replace('|', "\\|"),
            format_number(r.measured),
            format_number(r.expected),
            r.check.label(),
            tol,
            pass
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_compare_as_documented() {
        assert!(Row::within("a", "q", 1.001, 1.0, 0.002).pass);
        assert!(!Row::within("a", "q", 1.003, 1.0, 0.002).pass);
        assert!(!Row::within("a", "q", f64::NAN, 1.0, 0.002).pass);
        assert!(Row::at_least("a", "q", 2.0, 1.9).pass);
        assert!(!Row::at_least("a", "q", f64::NAN, 1.9).pass);
        assert!(Row::at_most("a", "q", 1e-12, 1e-11).pass);
        assert!(!Row::at_most("a", "q", f64::NAN, 1e-11).pass);
    }
}
