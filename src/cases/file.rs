//! Case files (TOML): physics in dimensionless inputs, numerics, run control.
//!
//! Every section and key has a default (the paper's base case, Fig. 1); unknown keys are
//! refused with their name and the closest valid one, so that a misspelt option never silently
//! falls back to a default. The sections `[derived]` and `[build]` that a run writes into its
//! `case.resolved.toml` are ignored on input, so a resolved case is itself a valid case file.
//! The documentation of every key is in [`super::reference`].

use super::{CaseInputs, PlacementKind};
use crate::coupling::CouplingOptions;
use crate::fluid::GhostRelaxation;
use crate::particles::{ClosureOptions, Integrator};
use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

/// A whole case file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct CaseFile {
    /// Dimensionless physics.
    pub physics: Physics,
    /// Discretisation and execution.
    pub numerics: Numerics,
    /// Duration and sampling.
    pub run: RunControl,
    /// Derived lattice parameters written by a run; ignored on input.
    #[serde(skip_serializing)]
    pub derived: Option<toml::Table>,
    /// Provenance written by a run; ignored on input.
    #[serde(skip_serializing)]
    pub build: Option<toml::Table>,
}

/// `[physics]`: the dimensionless description (Sec. III).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Physics {
    /// Particle Reynolds number `Re_p = V_t d_p/ν`.
    pub re_p: f64,
    /// Particle volume fraction `φ_p`.
    pub phi: f64,
    /// `ρ_p/ρ_l`.
    pub density_ratio: f64,
    /// `L/d_p`.
    pub l_over_dp: f64,
    /// `d_p/h`.
    pub dp_over_h: f64,
    /// A particle count instead of the one `phi` gives.
    pub particles: Option<usize>,
    /// `random` or `fcc`.
    pub placement: PlacementKind,
    /// Seed of the random placement.
    pub seed: u64,
    /// Particles act on the fluid (two-way coupling).
    pub two_way: bool,
    /// Volume-fraction terms in the fluid equations (`φ_l` in the back-coupling, `f^φ`).
    pub volume_fraction_terms: bool,
    /// Self-interaction correction (not in the paper).
    pub self_correction: bool,
    /// The compensating body force: `weight` (Sec. III) or `total_momentum`.
    pub compensation: crate::coupling::Compensation,
    /// Closure options (`[physics.closures]`).
    pub closures: ClosureOptions,
}

impl Default for Physics {
    fn default() -> Self {
        let base = CaseInputs::paper_base();
        let coupling = CouplingOptions::default();
        Self {
            re_p: base.re_p,
            phi: base.phi,
            density_ratio: base.density_ratio,
            l_over_dp: base.l_over_dp,
            dp_over_h: base.dp_over_h,
            particles: None,
            placement: PlacementKind::Random,
            seed: base.seed,
            two_way: coupling.two_way,
            volume_fraction_terms: coupling.volume_fraction_terms,
            self_correction: coupling.self_correction,
            compensation: coupling.compensation,
            closures: ClosureOptions::default(),
        }
    }
}

/// `[numerics]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Numerics {
    /// Time steps per Stokes time (1000 in the paper).
    pub steps_per_stokes: f64,
    /// Fluid kernel name.
    pub kernel: String,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Particle integrator.
    pub integrator: Integrator,
    /// Ghost relaxation at step counts other than the paper's (issue #15).
    pub ghost_relaxation: GhostRelaxation,
}

impl Default for Numerics {
    fn default() -> Self {
        Self {
            steps_per_stokes: 1000.0,
            kernel: "fast".to_string(),
            threads: None,
            integrator: Integrator::Exponential,
            ghost_relaxation: GhostRelaxation::default(),
        }
    }
}

/// `[run]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunControl {
    /// Duration in Stokes times (5000 in the paper).
    pub duration_stokes: f64,
    /// Start of the averaging window in Stokes times (the paper averages the last 2500 of
    /// 5000); by default the second half of the run.
    pub average_from_stokes: Option<f64>,
    /// Interval between samples of the time series, in Stokes times (5 in the paper).
    pub sample_every_stokes: f64,
    /// Interval between VTK outputs of the fluid and the particles, in Stokes times (none by
    /// default).
    pub output_every_stokes: Option<f64>,
    /// Interval between checkpoints, in Stokes times (a checkpoint is also written at the end
    /// and on SIGINT/SIGTERM).
    pub checkpoint_every_stokes: f64,
}

impl Default for RunControl {
    fn default() -> Self {
        Self {
            duration_stokes: 5000.0,
            average_from_stokes: None,
            sample_every_stokes: 5.0,
            output_every_stokes: None,
            checkpoint_every_stokes: 50.0,
        }
    }
}

impl RunControl {
    /// Start of the averaging window in Stokes times.
    pub fn average_from(&self) -> f64 {
        self.average_from_stokes
            .unwrap_or(0.5 * self.duration_stokes)
    }
}

/// A case file that cannot be read.
#[derive(Debug, Error)]
pub enum CaseFileError {
    /// The file cannot be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Malformed TOML or unknown keys (the message carries line and column).
    #[error("{path}: {message}")]
    Parse {
        /// The path.
        path: String,
        /// The parser's message.
        message: String,
    },
    /// Values outside their ranges.
    #[error("{path}: {message}")]
    Invalid {
        /// The path.
        path: String,
        /// What is wrong.
        message: String,
    },
}

/// Closure options added after run folders and checkpoints existed, with their defaults: at
/// the default they are left out of [`CaseFile::physics_fingerprint`].
const LATER_CLOSURE_OPTIONS: &[(&str, &str)] = &[("hindrance_volume_fraction", "local")];

impl CaseFile {
    /// Parses TOML text (`origin` names it in messages).
    pub fn parse(text: &str, origin: &str) -> Result<Self, CaseFileError> {
        let mut file: CaseFile = toml::from_str(text).map_err(|e| CaseFileError::Parse {
            path: origin.to_string(),
            message: with_suggestion(&e.to_string()),
        })?;
        // a run's resolved case names every key; one written before `ghost_relaxation`
        // existed ran with the printed factors at every count
        if file.derived.is_some() && !text_names_key(text, "numerics", "ghost_relaxation") {
            file.numerics.ghost_relaxation = GhostRelaxation::Fixed;
        }
        file.validate_run()
            .map_err(|message| CaseFileError::Invalid {
                path: origin.to_string(),
                message,
            })?;
        Ok(file)
    }

    /// Reads and parses a case file.
    pub fn read(path: &Path) -> Result<Self, CaseFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| CaseFileError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    fn validate_run(&self) -> Result<(), String> {
        let r = &self.run;
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "run.{name} = {v} must be a positive number of Stokes times"
                ))
            }
        };
        positive("duration_stokes", r.duration_stokes)?;
        positive("sample_every_stokes", r.sample_every_stokes)?;
        positive("checkpoint_every_stokes", r.checkpoint_every_stokes)?;
        if let Some(v) = r.output_every_stokes {
            positive("output_every_stokes", v)?;
        }
        if let Some(a) = r.average_from_stokes {
            if !(a.is_finite() && a >= 0.0 && a < r.duration_stokes) {
                return Err(format!(
                    "run.average_from_stokes = {a} must lie in [0, duration_stokes = {}) so that the averaging window holds samples",
                    r.duration_stokes
                ));
            }
        }
        if r.sample_every_stokes > r.duration_stokes {
            return Err(format!(
                "run.sample_every_stokes = {} is longer than run.duration_stokes = {}: the run would take no sample",
                r.sample_every_stokes, r.duration_stokes
            ));
        }
        if self.numerics.threads == Some(0) {
            return Err(
                "numerics.threads = 0: use at least 1 (or leave it out for all cores)".to_string(),
            );
        }
        crate::fluid::kernel_by_name(&self.numerics.kernel)
            .map_err(|e| format!("numerics.kernel: {e}"))?;
        Ok(())
    }

    /// The part of the case that determines the results (physics and numerics, not the thread
    /// count nor the run control), as canonical TOML: checkpoints carry its hash.
    pub fn physics_fingerprint(&self) -> String {
        let mut numerics = self.numerics.clone();
        numerics.threads = None;
        let mut table = toml::Table::new();
        let mut physics = toml::Value::try_from(&self.physics).expect("serialise");
        // options added after run folders existed: at their default they leave the
        // fingerprint as it was, so that those runs' checkpoints still resume
        if let Some(closures) = physics.get_mut("closures").and_then(|c| c.as_table_mut()) {
            for (key, default) in LATER_CLOSURE_OPTIONS {
                if closures.get(*key).and_then(|v| v.as_str()) == Some(*default) {
                    closures.remove(*key);
                }
            }
        }
        table.insert("physics".into(), physics);
        let mut numerics = toml::Value::try_from(&numerics).expect("serialise");
        // added after run folders existed: left out where it changes nothing (at the paper's
        // count both readings are the same scheme) and at the older runs' reading
        if self.numerics.steps_per_stokes == super::PAPER_STEPS_PER_STOKES
            || self.numerics.ghost_relaxation == GhostRelaxation::Fixed
        {
            if let Some(t) = numerics.as_table_mut() {
                t.remove("ghost_relaxation");
            }
        }
        table.insert("numerics".into(), numerics);
        toml::to_string(&table).expect("serialise")
    }

    /// The dimensionless inputs of the case.
    pub fn inputs(&self) -> CaseInputs {
        let p = &self.physics;
        CaseInputs {
            re_p: p.re_p,
            phi: p.phi,
            density_ratio: p.density_ratio,
            l_over_dp: p.l_over_dp,
            dp_over_h: p.dp_over_h,
            steps_per_stokes: self.numerics.steps_per_stokes,
            particles: p.particles,
            placement: p.placement,
            seed: p.seed,
            closures: p.closures,
            ghost_relaxation: self.numerics.ghost_relaxation,
            coupling: CouplingOptions {
                two_way: p.two_way,
                volume_fraction_terms: p.volume_fraction_terms,
                self_correction: p.self_correction,
                integrator: self.numerics.integrator,
                compensation: p.compensation,
            },
        }
    }
}

/// Whether the TOML `text` sets `key` in its table `[section]`.
fn text_names_key(text: &str, section: &str, key: &str) -> bool {
    toml::from_str::<toml::Table>(text)
        .ok()
        .and_then(|t| t.get(section)?.as_table()?.get(key).cloned())
        .is_some()
}

/// Appends "did you mean" with the closest valid name to serde's messages about unknown fields
/// and variants (``unknown field `x`, expected one of `a`, `b` ``).
fn with_suggestion(message: &str) -> String {
    let Some(line) = message
        .lines()
        .find(|l| l.starts_with("unknown field") || l.starts_with("unknown variant"))
    else {
        return message.trim_end().to_string();
    };
    let quoted: Vec<&str> = line.split('`').skip(1).step_by(2).collect();
    let Some((given, valid)) = quoted.split_first() else {
        return message.trim_end().to_string();
    };
    let closest = valid
        .iter()
        .map(|v| (strsim::normalized_damerau_levenshtein(given, v), *v))
        .filter(|(score, _)| *score > 0.3)
        .max_by(|a, b| a.0.total_cmp(&b.0));
    match closest {
        Some((_, name)) => format!("{}\ndid you mean `{name}`?", message.trim_end()),
        None => message.trim_end().to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An option added after checkpoints existed leaves their fingerprint as it was at its
    /// default (so they resume), and changes it otherwise.
    #[test]
    fn later_options_at_their_default_leave_the_fingerprint_unchanged() {
        let base = CaseFile::default();
        let printed = base.physics_fingerprint();
        for (key, _) in LATER_CLOSURE_OPTIONS {
            assert!(!printed.contains(key), "{printed}");
        }
        let mut other = base.clone();
        other.physics.closures.hindrance_volume_fraction =
            crate::particles::closures::MixtureDensity::DomainAverage;
        assert!(other
            .physics_fingerprint()
            .contains("hindrance_volume_fraction = \"domain_average\""));
    }

    /// A case file without `numerics.ghost_relaxation` takes the default; a run's resolved case
    /// written before the key existed ran with the printed factors and is read so. The
    /// fingerprint leaves the key out where it changes nothing (1000 steps per τ_s) and at
    /// `fixed` (the older runs'), so their checkpoints resume.
    #[test]
    fn ghost_relaxation_of_old_resolved_cases_and_in_the_fingerprint() {
        let plain = CaseFile::parse("[numerics]\nsteps_per_stokes = 20\n", "t").unwrap();
        assert_eq!(
            plain.numerics.ghost_relaxation,
            GhostRelaxation::StepInvariant
        );
        let old = CaseFile::parse(
            "[numerics]\nsteps_per_stokes = 20\n[derived]\nnu = 0.03\n",
            "t",
        )
        .unwrap();
        assert_eq!(old.numerics.ghost_relaxation, GhostRelaxation::Fixed);
        let new = CaseFile::parse(
            "[numerics]\nsteps_per_stokes = 20\nghost_relaxation = \"step_invariant\"\n[derived]\nnu = 0.03\n",
            "t",
        )
        .unwrap();
        assert_eq!(
            new.numerics.ghost_relaxation,
            GhostRelaxation::StepInvariant
        );
        assert!(!old.physics_fingerprint().contains("ghost_relaxation"));
        assert!(new
            .physics_fingerprint()
            .contains("ghost_relaxation = \"step_invariant\""));
        let paper = CaseFile::default();
        assert!(!paper.physics_fingerprint().contains("ghost_relaxation"));
    }

    #[test]
    fn empty_file_is_the_paper_base_case() {
        let f = CaseFile::parse("", "t").unwrap();
        assert_eq!(f.inputs(), CaseInputs::paper_base());
    }

    #[test]
    fn keys_are_read_and_unknown_keys_refused() {
        let f = CaseFile::parse(
            "[physics]\nre_p = 0.33\nphi = 0.005\n[physics.closures]\nadded_mass = 0.5\ndrag_law = \"schiller_naumann\"\n[numerics]\nsteps_per_stokes = 50\n",
            "t",
        )
        .unwrap();
        assert_eq!(f.physics.re_p, 0.33);
        assert_eq!(f.physics.closures.added_mass, 0.5);
        assert_eq!(f.inputs().steps_per_stokes, 50.0);
        let err = CaseFile::parse("[physics]\nre = 0.3\n", "t")
            .unwrap_err()
            .to_string();
        assert!(err.contains("unknown field `re`"), "{err}");
        assert!(err.contains("did you mean `re_p`?"), "{err}");
        let err = CaseFile::parse("[numerics]\nintegrator = \"exponentail\"\n", "t")
            .unwrap_err()
            .to_string();
        assert!(err.contains("did you mean `exponential`?"), "{err}");
        let err = CaseFile::parse("[physics]\nre_p = \n", "case.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2"), "{err}");
        assert!(CaseFile::parse("[run]\nduration_stokes = -1\n", "t").is_err());
    }

    use proptest::prelude::*;

    /// A valid file to mutate: every section, nested tables, strings, numbers and booleans.
    const SEED_FILE: &str = "[physics]\nre_p = 0.05\nphi = 0.01\nl_over_dp = 40\nplacement = \"fcc\"\ntwo_way = true\n[physics.closures]\nlift = \"off\"\nadded_mass = 0.5\n[numerics]\nsteps_per_stokes = 100\nkernel = \"fast\"\nthreads = 2\n[run]\nduration_stokes = 10\nsample_every_stokes = 1\noutput_every_stokes = 5\n";

    /// Parsing and deriving never panic: any text is a clean error or a valid case.
    fn parse_and_derive(text: &str) {
        if let Ok(file) = CaseFile::parse(text, "fuzz") {
            let _ = crate::cases::derive(&file.inputs());
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        #[test]
        fn random_text_never_panics(text in "\\PC{0,200}") {
            parse_and_derive(&text);
        }

        #[test]
        fn mutated_files_never_panic(
            edits in proptest::collection::vec((0usize..400, 0u8..5, "[ -~\n]{0,6}"), 1..6)
        ) {
            let mut text: Vec<char> = SEED_FILE.chars().collect();
            for (at, kind, piece) in edits {
                let at = at % (text.len() + 1);
                match kind {
                    0 => { text.splice(at..at, piece.chars()); }
                    1 => { let end = (at + piece.len()).min(text.len()); text.drain(at..end); }
                    2 => { let end = (at + piece.len()).min(text.len()); text.splice(at..end, piece.chars()); }
                    // numbers are where the ranges are: put extreme ones in
                    3 => { text.splice(at..at, "-1e308".chars()); }
                    _ => { text.splice(at..at, "0".chars()); }
                }
            }
            let text: String = text.into_iter().collect();
            parse_and_derive(&text);
        }
    }

    #[test]
    fn the_seed_file_is_valid() {
        let f = CaseFile::parse(SEED_FILE, "t").unwrap();
        assert!(crate::cases::derive(&f.inputs()).is_ok());
    }
}
