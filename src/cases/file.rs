//! Case files (TOML): physics in dimensionless inputs, numerics, run control.
//!
//! Every section and key has a default (the paper's base case, Fig. 1); unknown keys are
//! refused with their name, so that a misspelt option never silently falls back to a default.

use super::{CaseInputs, PlacementKind};
use crate::coupling::CouplingOptions;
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
}

impl Default for Numerics {
    fn default() -> Self {
        Self {
            steps_per_stokes: 1000.0,
            kernel: "reference".to_string(),
            threads: None,
            integrator: Integrator::Exponential,
        }
    }
}

/// `[run]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunControl {
    /// Duration in Stokes times (5000 in the paper).
    pub duration_stokes: f64,
    /// Interval between samples of the time series, in Stokes times (5 in the paper).
    pub sample_every_stokes: f64,
}

impl Default for RunControl {
    fn default() -> Self {
        Self {
            duration_stokes: 5000.0,
            sample_every_stokes: 5.0,
        }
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

impl CaseFile {
    /// Parses TOML text (`origin` names it in messages).
    pub fn parse(text: &str, origin: &str) -> Result<Self, CaseFileError> {
        let file: CaseFile = toml::from_str(text).map_err(|e| CaseFileError::Parse {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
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
        if !(r.duration_stokes.is_finite() && r.duration_stokes > 0.0) {
            return Err(format!(
                "run.duration_stokes = {} must be positive",
                r.duration_stokes
            ));
        }
        if !(r.sample_every_stokes.is_finite() && r.sample_every_stokes > 0.0) {
            return Err(format!(
                "run.sample_every_stokes = {} must be positive",
                r.sample_every_stokes
            ));
        }
        if self.numerics.threads == Some(0) {
            return Err("numerics.threads must be at least 1".to_string());
        }
        Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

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
        let err = CaseFile::parse("[physics]\nre_p = \n", "case.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2"), "{err}");
        assert!(CaseFile::parse("[run]\nduration_stokes = -1\n", "t").is_err());
    }
}
