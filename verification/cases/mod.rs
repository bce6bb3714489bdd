//! The verification cases, shared by `cargo test` (the harness in `verification/main.rs`) and
//! `sedlbm verify`. Each case runs on any fluid kernel by name and returns rows of measured
//! against expected values with a stated tolerance; `verification/README.md` says what each
//! case proves and why its tolerance is what it is.

pub mod fluid;
pub mod kernels;
pub mod measure;
pub mod particles;
pub mod report;
pub mod statistics;
pub mod suspension;
pub mod timestep;

use crate::fluid::FluidKernel;
pub use report::{Check, Report, Row};

/// Suites of cases. `Quick` cases also belong to `Full`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Suite {
    /// The default suite: every case that proves a capability, sized for minutes on 2 cores.
    Quick,
    /// Adds heavier variants.
    Full,
}

impl Suite {
    /// Parses `quick` or `full`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "quick" => Some(Suite::Quick),
            "full" => Some(Suite::Full),
            _ => None,
        }
    }

    /// Name as used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Suite::Quick => "quick",
            Suite::Full => "full",
        }
    }
}

/// The function that runs a case on a kernel.
pub type CaseFn = Box<dyn Fn(&dyn FluidKernel) -> Vec<Row> + Send + Sync>;

/// One verification case: a group of rows computed together.
pub struct Case {
    /// Common prefix of the case's row ids, e.g. `shear_wave/x/nu=0.01`.
    pub name: String,
    /// Ids of the rows the case produces.
    pub row_ids: Vec<String>,
    /// The smallest suite that contains the case.
    pub suite: Suite,
    /// Runs the case.
    pub run: CaseFn,
}

impl Case {
    /// A case of `suite` with the given row ids.
    pub fn new(
        name: impl Into<String>,
        row_ids: Vec<String>,
        suite: Suite,
        run: impl Fn(&dyn FluidKernel) -> Vec<Row> + Send + Sync + 'static,
    ) -> Self {
        Self {
            name: name.into(),
            row_ids,
            suite,
            run: Box::new(run),
        }
    }

    /// Whether the case belongs to `suite`.
    pub fn in_suite(&self, suite: Suite) -> bool {
        self.suite <= suite
    }

    /// Whether the pattern selects this case (its name or any of its row ids).
    pub fn matches(&self, pattern: &str) -> bool {
        pattern_matches(pattern, &self.name)
            || self.row_ids.iter().any(|id| pattern_matches(pattern, id))
    }
}

/// Every verification case, in the order of the table.
pub fn all_cases() -> Vec<Case> {
    let mut cases = fluid::cases();
    cases.extend(particles::cases());
    cases.extend(kernels::cases());
    cases.extend(statistics::cases());
    cases.extend(suspension::cases());
    cases.extend(timestep::cases());
    cases
}

/// `pattern` with `*` (any run of characters) and `?` (one character) is a glob over the whole
/// id; without them it is a substring.
pub fn pattern_matches(pattern: &str, id: &str) -> bool {
    if !pattern.contains(['*', '?']) {
        return id.contains(pattern);
    }
    fn glob(p: &[char], s: &[char]) -> bool {
        match (p.first(), s.first()) {
            (None, None) => true,
            (Some('*'), _) => glob(&p[1..], s) || (!s.is_empty() && glob(p, &s[1..])),
            (Some('?'), Some(_)) => glob(&p[1..], &s[1..]),
            (Some(a), Some(b)) if a == b => glob(&p[1..], &s[1..]),
            _ => false,
        }
    }
    let p: Vec<char> = pattern.chars().collect();
    let s: Vec<char> = id.chars().collect();
    glob(&p, &s)
}

/// Runs the cases of `suite` that match `pattern` (all if `None`) on `kernel`, calling
/// `on_row` for each row as it is produced (rows outside the pattern are dropped).
pub fn run_cases(
    suite: Suite,
    pattern: Option<&str>,
    kernel: &dyn FluidKernel,
    on_row: impl FnMut(&Row),
) -> Vec<Row> {
    run_cases_until(suite, pattern, kernel, on_row, &|| false)
}

/// [`run_cases`], starting no further case once `stop()` is true (a signal, say).
pub fn run_cases_until(
    suite: Suite,
    pattern: Option<&str>,
    kernel: &dyn FluidKernel,
    mut on_row: impl FnMut(&Row),
    stop: &dyn Fn() -> bool,
) -> Vec<Row> {
    let mut rows = Vec::new();
    for case in all_cases() {
        if !case.in_suite(suite) || !pattern.is_none_or(|p| case.matches(p)) {
            continue;
        }
        if stop() {
            break;
        }
        for row in (case.run)(kernel) {
            // Rows that compare kernels carry their own label.
            let row = if row.kernel.is_empty() {
                row.with_kernel(kernel.name())
            } else {
                row
            };
            assert!(
                case.row_ids.contains(&row.id),
                "case {} produced the undeclared row id {}",
                case.name,
                row.id
            );
            let keep = pattern
                .is_none_or(|p| pattern_matches(p, &row.id) || pattern_matches(p, &case.name));
            if keep {
                on_row(&row);
                rows.push(row);
            }
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns() {
        assert!(pattern_matches("shear_wave/x", "shear_wave/x/nu=0.01/L=64"));
        assert!(pattern_matches(
            "shear_wave/*/L=64",
            "shear_wave/xy/nu=0.01/L=64"
        ));
        assert!(!pattern_matches(
            "shear_wave/*/L=64",
            "shear_wave/xy/nu=0.01/L=32"
        ));
        assert!(pattern_matches("*nu=0.1?", "taylor_green/nu=0.1/"));
    }

    #[test]
    fn row_ids_are_unique_and_cases_declare_them() {
        let cases = all_cases();
        let mut names: Vec<&str> = cases.iter().map(|c| c.name.as_str()).collect();
        names.sort();
        let before = names.len();
        names.dedup();
        assert_eq!(before, names.len(), "case names must be unique");
        let mut ids: Vec<&str> = cases
            .iter()
            .flat_map(|c| c.row_ids.iter().map(|s| s.as_str()))
            .collect();
        ids.sort();
        let before = ids.len();
        ids.dedup();
        assert_eq!(before, ids.len(), "row ids must be unique");
        for case in &cases {
            assert!(!case.row_ids.is_empty());
            for id in &case.row_ids {
                assert!(id.starts_with(&case.name), "{id} outside {}", case.name);
            }
        }
    }
}
