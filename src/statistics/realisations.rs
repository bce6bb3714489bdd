//! The mean over independent realisations (runs of one case with different seeds) of a
//! window mean, with its spread.
//!
//! Where bursts keep one run's block analysis from a plateau, its own error is a lower bound
//! and says nothing of how far another realisation's window mean lies. Independent seeds do:
//! their window means `m_1 … m_N` are independent draws, so `m̄ = Σ m_i / N`, the spread of
//! one realisation is the sample standard deviation `s = [Σ (m_i − m̄)² / (N − 1)]^{1/2}`, and
//! the standard error of `m̄` is `s/√N` (with `N − 1` degrees of freedom: from two runs a
//! rough figure).

use serde::Serialize;

/// The mean of one quantity over realisations.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RealisationEstimate {
    /// Realisations `N`.
    pub runs: usize,
    /// `m̄`, the mean of the window means.
    pub mean: f64,
    /// `s`, the sample standard deviation of the window means (NaN for one run).
    pub spread: f64,
    /// `s/√N`, the standard error of `m̄` (NaN for one run).
    pub stderr: f64,
}

impl RealisationEstimate {
    /// From the window means of `N ≥ 1` realisations.
    ///
    /// # Panics
    /// If `means` is empty.
    pub fn from_means(means: &[f64]) -> Self {
        assert!(!means.is_empty(), "at least one realisation");
        let n = means.len() as f64;
        let mean = means.iter().sum::<f64>() / n;
        let spread = if means.len() > 1 {
            (means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            f64::NAN
        };
        Self {
            runs: means.len(),
            mean,
            spread,
            stderr: spread / n.sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Window means 0.2, 0.3, 0.4: m̄ = 0.3, s = 0.1, s/√3 = 0.057735.
    #[test]
    fn mean_spread_and_standard_error_of_three_realisations() {
        let e = RealisationEstimate::from_means(&[0.2, 0.4, 0.3]);
        assert_eq!(e.runs, 3);
        assert_relative_eq!(e.mean, 0.3, max_relative = 1e-15);
        assert_relative_eq!(e.spread, 0.1, max_relative = 1e-14);
        assert_relative_eq!(e.stderr, 0.1 / 3f64.sqrt(), max_relative = 1e-14);
        let one = RealisationEstimate::from_means(&[0.7]);
        assert_eq!(one.mean, 0.7);
        assert!(one.spread.is_nan() && one.stderr.is_nan());
    }
}
