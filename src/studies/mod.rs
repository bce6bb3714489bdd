//! The paper's studies as campaigns of cases (Sec. III): which runs each figure needs, in the
//! paper's sizes (`paper`) or reduced ones (`quick`, which says what it changed), the
//! quantities read from each run, and the reference lines of the paper and the literature.
//! Running them is `crate::io::campaign`; this module only defines and evaluates.

mod catalogue;
pub mod eq20;
pub mod fit_report;
pub mod fits;
pub mod prediction;

pub use catalogue::{study, STUDIES};

use crate::cases::file::CaseFile;
use crate::cases::settings::Setting;
use serde_json::Value;

/// Sizes of a study.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// Smaller boxes, fewer steps per Stokes time, shorter runs.
    Quick,
    /// The paper's sizes and durations (Sec. III: 1000 steps per τ_s, 5000 τ_s, averages over
    /// the last 2500 sampled every 5).
    Paper,
    /// The paper's sizes, durations and sampling at [`CONVERGED_STEPS_PER_STOKES`] steps per
    /// τ_s, the count that `timestep/*` and the equivalence runs of issue #15 show equivalent
    /// to the paper's 1000 (step-invariant ghost relaxation, the default).
    Converged,
}

/// Steps per Stokes time of [`Preset::Converged`] (issue #15; README, "Time-step
/// independence").
pub const CONVERGED_STEPS_PER_STOKES: f64 = 50.0;

impl Preset {
    /// Parses `quick`, `paper` or `converged`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "quick" => Ok(Self::Quick),
            "paper" => Ok(Self::Paper),
            "converged" => Ok(Self::Converged),
            other => Err(format!(
                "unknown preset '{other}'; use quick, paper or converged"
            )),
        }
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Quick => "quick",
            Self::Paper => "paper",
            Self::Converged => "converged",
        }
    }
}

/// One run of a study.
#[derive(Clone, Debug)]
pub struct Point {
    /// Folder name of the run (unique in the study).
    pub label: String,
    /// Series it belongs to in the plots (e.g. `Re_p = 0.05`).
    pub group: String,
    /// Abscissa in the plots.
    pub x: f64,
    /// The case.
    pub case: CaseFile,
    /// A single-particle run that normalises this group's settling velocity (`V_1`).
    pub single: bool,
}

impl Point {
    /// Whether `self` is the single-particle run that normalises `other` (reading S3): the
    /// same physics, numerics and kernel except for the particles (their number, φ, placement
    /// and seed); its duration and sampling may differ.
    pub fn normalises(&self, other: &Point) -> bool {
        let strip = |c: &CaseFile| {
            let mut physics = c.physics.clone();
            physics.particles = None;
            physics.phi = 0.0;
            physics.placement = crate::cases::PlacementKind::Random;
            physics.seed = 0;
            (physics, c.numerics.clone())
        };
        self.single && !other.single && strip(&self.case) == strip(&other.case)
    }
}

/// A reference value for a quantity at a point: `(value, source)`.
pub type Reference = fn(&CaseFile) -> Option<(f64, &'static str)>;

/// A study: its runs, the quantities it reports and their references.
#[derive(Clone, Debug)]
pub struct Study {
    /// Name (`fig5`, ...).
    pub name: &'static str,
    /// What it shows.
    pub title: &'static str,
    /// The preset.
    pub preset: Preset,
    /// Name of the abscissa.
    pub x_name: &'static str,
    /// Quantities reported per point, each with its reference (if the paper or the literature
    /// states one).
    pub quantities: Vec<(&'static str, Option<Reference>)>,
    /// The runs.
    pub points: Vec<Point>,
    /// What the quick preset changed from the paper's set-up.
    pub changes: Vec<String>,
    /// The study whose run folders hold the runs (its own name unless it analyses another's).
    pub runs_of: &'static str,
    /// The fits its report makes.
    pub fits: Vec<FitKind>,
    /// Settings applied to every run (`sedlbm reproduce --set KEY=VALUE`), in order.
    pub settings: Vec<Setting>,
    /// The runs a partial report leaves out because they have not finished
    /// (`sedlbm collect --partial`); empty for a whole study.
    pub left_out: Vec<String>,
}

impl Study {
    /// The study with `settings` applied to every run (`--set`). A key whose value differs
    /// between the study's runs is what the study varies, and is refused; so is a value the
    /// key does not accept.
    pub fn with_settings(mut self, settings: &[Setting]) -> Result<Self, String> {
        for s in settings {
            let first = self.points.first().map(|p| s.current(&p.case));
            if let Some(varied) = self
                .points
                .iter()
                .find(|p| Some(s.current(&p.case)) != first)
            {
                return Err(format!(
                    "--set {}: the study {} varies {} between its runs (run {} differs from {}); choose another study or key",
                    s.text, self.name, s.key, varied.label, self.points[0].label
                ));
            }
            for p in &mut self.points {
                p.case = s.apply(&p.case)?;
            }
            self.settings.push(s.clone());
        }
        Ok(self)
    }
}

/// A fit a study's report makes over its points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FitKind {
    /// `quantity = k (1 − φ)^n` per group (Figs. 5, 13), with the actual φ of each run.
    RichardsonZaki(&'static str),
    /// Eq. (20) per group, then `C₁,∥`, `C₂` and `γ_a = C₁,∥/C₁,⊥` as `a Re^b φ^c` across the
    /// groups (Sec. III E).
    Eq20,
    /// The functions the `eq20` study fitted (read from its `summary.json` beside this study's
    /// folder) against each run's amplitudes: `C₁,∥ φ^{1/3}` for ΔV_∥/⟨V_∥⟩ and for
    /// `γ_a ΔV_⊥/⟨V_∥⟩`, with the box size against `L_s` (Fig. 12, and the Re_p sweeps of
    /// Fig. 7, as Sec. III E checks them).
    Eq20ClosedForm,
}

/// One study of the list: its name, what it shows, whose runs it analyses and the fits its
/// report makes.
#[derive(Clone, Copy, Debug)]
pub struct StudyEntry {
    /// Name (`fig5`, ...).
    pub name: &'static str,
    /// What it shows.
    pub what: &'static str,
    /// The study whose run folders hold its runs (its own name unless it analyses another's).
    pub runs_of: &'static str,
    /// The fits of its report.
    pub fits: &'static [FitKind],
}

/// `(value, standard error)` of a quantity in a run's `summary.json`.
pub fn quantity(summary: &Value, name: &str) -> Option<(f64, f64)> {
    let w = &summary["window"];
    let est = |key: &str| {
        let e = &w[key];
        Some((
            e["mean"].as_f64()?,
            e["stderr"].as_f64().unwrap_or(f64::NAN),
        ))
    };
    match name {
        "xi_over_separation" => Some((
            w["correlation"]["xi_horizontal_over_separation"].as_f64()?,
            f64::NAN,
        )),
        "xi_vertical_over_separation" => Some((
            w["correlation"]["xi_vertical_over_separation"].as_f64()?,
            f64::NAN,
        )),
        other => est(other),
    }
}

/// `a/b` with the standard error from the relative errors in quadrature.
pub fn ratio((a, sa): (f64, f64), (b, sb): (f64, f64)) -> (f64, f64) {
    let r = a / b;
    (r, r.abs() * relative_in_quadrature((a, sa), (b, sb)))
}

/// `a·b` with the standard error from the relative errors in quadrature.
pub fn product((a, sa): (f64, f64), (b, sb): (f64, f64)) -> (f64, f64) {
    let p = a * b;
    (p, p.abs() * relative_in_quadrature((a, sa), (b, sb)))
}

/// `√((σ_a/a)² + (σ_b/b)²)`: the relative error of a product or quotient of independent
/// estimates (first order).
fn relative_in_quadrature((a, sa): (f64, f64), (b, sb): (f64, f64)) -> f64 {
    ((sa / a).powi(2) + (sb / b).powi(2)).sqrt()
}
