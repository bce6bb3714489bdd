//! The mean of a correlated time series and its standard error.
//!
//! Samples of a suspension taken 5 τ_s apart are not independent (validation note D6), so the
//! naive `σ/√N` understates the error. Two estimates are given:
//! * block averaging (Flyvbjerg & Petersen, J. Chem. Phys. 91, 461, 1989): the series is halved
//!   repeatedly by averaging neighbours; the standard error of the mean of the block means,
//!   `SE_k = s_k/√(n_k − 1)`, grows with the block size until the blocks are longer than the
//!   correlation time and then stays on a plateau; `SE_k` is known to a relative error of
//!   `1/√(2(n_k − 1))`. The estimate taken (reading S2 of `verification/README.md`) is the
//!   first level `k` followed by at least two
//!   larger levels (each with at least [`MIN_BLOCKS`] blocks), all of which lie no more than
//!   two combined errors `2√(err_k² + err_j²)` above it;
//! * the integral correlation time `τ_int = 1/2 + Σ_{k=1}^{M} ρ_k` (in samples) with Sokal's
//!   automatic window: the smallest `M ≥ c τ_int(M)`, `c = 6` (A. D. Sokal, "Monte Carlo
//!   methods in statistical mechanics", Cargèse lectures 1996; Madras & Sokal, J. Stat. Phys.
//!   50, 109, 1988), so that `SE² ≈ 2 τ_int σ²/N` and the series holds `N/(2τ_int)`
//!   independent samples. The variance of the estimate is `≈ 2(2M + 1) τ_int²/N`.

/// Fewest blocks a level of the block analysis may have.
pub const MIN_BLOCKS: usize = 8;

/// The mean of a series with its uncertainty.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SeriesEstimate {
    /// Number of samples.
    pub samples: usize,
    /// Mean.
    pub mean: f64,
    /// Standard deviation of the samples.
    pub std_dev: f64,
    /// Standard error of the mean from block averaging.
    pub stderr: f64,
    /// Block length (in samples) at which the block estimate was taken.
    pub block: usize,
    /// Whether the block estimate reached a plateau (otherwise the series is too short for its
    /// correlation time and `stderr` is a lower bound).
    pub converged: bool,
    /// Integral correlation time in samples.
    pub correlation_time: f64,
    /// The summation window `M` of `correlation_time` (lags).
    #[serde(default)]
    pub correlation_window: usize,
    /// `N/(2τ_int)`, the number of independent samples.
    pub independent_samples: f64,
}

impl SeriesEstimate {
    /// The standard error with `decimals` digits, or `n/a` where the series is too short for
    /// block averaging (fewer than [`MIN_BLOCKS`] samples): never a bare NaN in a summary.
    pub fn stderr_text(&self, decimals: usize) -> String {
        if self.stderr.is_finite() {
            format!("{:.d$}", self.stderr, d = decimals)
        } else {
            format!("n/a ({} samples, fewer than {MIN_BLOCKS})", self.samples)
        }
    }

    /// `mean ± stderr` with `decimals` digits for a printed summary ([`Self::stderr_text`]),
    /// marked `*` (a lower bound) where the blocks reach no plateau.
    pub fn mean_pm_stderr(&self, decimals: usize) -> String {
        let star = if self.converged || !self.stderr.is_finite() {
            ""
        } else {
            "*"
        };
        format!(
            "{:.d$} ± {}{star}",
            self.mean,
            self.stderr_text(decimals),
            d = decimals
        )
    }
}

fn mean_var(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var)
}

/// Sokal's window constant `c` of [`integral_correlation_time`].
pub const SOKAL_WINDOW: f64 = 6.0;

/// The integral correlation time of `x` in samples and its window `M` (see the module
/// documentation); `(1/2, 0)` for a constant or too short series.
pub fn integral_correlation_time(x: &[f64]) -> (f64, usize) {
    let (mean, var) = mean_var(x);
    if x.len() < 2 || var == 0.0 {
        return (0.5, 0);
    }
    let n = x.len();
    let mut tau = 0.5;
    for lag in 1..n / 2 {
        let rho = (0..n - lag)
            .map(|i| (x[i] - mean) * (x[i + lag] - mean))
            .sum::<f64>()
            / ((n - lag) as f64 * var);
        tau += rho;
        if lag as f64 >= SOKAL_WINDOW * tau {
            return (tau, lag);
        }
    }
    (tau, n / 2 - 1)
}

/// The mean of `x` with its standard error (the block estimate needs at least [`MIN_BLOCKS`]
/// samples; with fewer it is NaN).
pub fn block_average(x: &[f64]) -> SeriesEstimate {
    let n = x.len();
    let (mean, var) = if n == 0 {
        (f64::NAN, f64::NAN)
    } else {
        mean_var(x)
    };
    // (block length, SE, error of SE) per level
    let mut levels: Vec<(usize, f64, f64)> = Vec::new();
    let mut blocks = x.to_vec();
    let mut length = 1;
    while blocks.len() >= MIN_BLOCKS.max(2) {
        let m = blocks.len() as f64;
        let (_, v) = mean_var(&blocks);
        let se = (v / (m - 1.0)).sqrt();
        levels.push((length, se, se / (2.0 * (m - 1.0)).sqrt()));
        blocks = blocks
            .chunks_exact(2)
            .map(|p| 0.5 * (p[0] + p[1]))
            .collect();
        length *= 2;
    }
    // a plateau needs two larger levels to be seen on
    let plateau = (0..levels.len().saturating_sub(2)).find(|&k| {
        let (_, se, err) = levels[k];
        levels[k + 1..]
            .iter()
            .all(|&(_, s, e)| s <= se + 2.0 * (err * err + e * e).sqrt())
    });
    let (block, stderr, converged) = match (plateau, levels.last()) {
        (Some(k), _) => (levels[k].0, levels[k].1, true),
        (None, Some(&(b, se, _))) => (b, se, false),
        (None, None) => (n, f64::NAN, false),
    };
    let (tau, window) = integral_correlation_time(x);
    // an anti-correlated series (or round-off on a nearly constant one) can sum to τ ≤ 0,
    // which no variance of the mean allows: reported as 0, and the independent samples are
    // never more than the samples
    let tau = tau.max(0.0);
    SeriesEstimate {
        samples: n,
        mean,
        std_dev: var.sqrt(),
        stderr,
        block,
        converged,
        correlation_time: tau,
        correlation_window: window,
        independent_samples: (n as f64 / (2.0 * tau)).min(n as f64),
    }
}

/// An AR(1) series `x_{i+1} = a x_i + √(1 − a²) ξ_i` with unit variance (Gaussian ξ from the
/// seeded generator): its integral correlation time is `(1 + a)/(2(1 − a))` samples and the
/// variance of its mean `(1 + a)/((1 − a) N)` for large N. Used by the verification.
pub fn ar1_series(a: f64, n: usize, seed: u64) -> Vec<f64> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut gauss = || {
        // Box–Muller
        let u: f64 = 1.0 - rng.random::<f64>();
        let v: f64 = rng.random::<f64>();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    };
    let mut x = Vec::with_capacity(n);
    let mut state = gauss();
    for _ in 0..n {
        x.push(state);
        state = a * state + (1.0 - a * a).sqrt() * gauss();
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An alternating series has ρ(1) = −1, so the windowed sum gives τ < 0: reported as 0,
    /// with the independent samples capped at the samples.
    #[test]
    fn an_anti_correlated_series_gets_no_negative_correlation_time() {
        let x: Vec<f64> = (0..256)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        assert!(integral_correlation_time(&x).0 < 0.0);
        let e = block_average(&x);
        assert_eq!(e.correlation_time, 0.0);
        assert_eq!(e.independent_samples, 256.0);
        assert_eq!(e.mean, 0.0);
    }

    /// A series too short for block averaging prints its error as `n/a` with the sample
    /// count, never NaN; a long white-noise series prints the error with no `*`, and an
    /// estimate without a plateau is starred.
    #[test]
    fn printed_errors_are_never_nan() {
        let short = block_average(&[1.0, 2.0, 3.0]);
        assert!(short.stderr.is_nan());
        assert_eq!(
            short.mean_pm_stderr(3),
            format!("2.000 ± n/a (3 samples, fewer than {MIN_BLOCKS})")
        );
        let long = block_average(&ar1_series(0.0, 4096, 5));
        assert!(long.converged);
        let text = long.mean_pm_stderr(4);
        assert!(!text.contains("NaN") && !text.ends_with('*'), "{text}");
        assert_eq!(text, format!("{:.4} ± {:.4}", long.mean, long.stderr));
        let cut = SeriesEstimate {
            converged: false,
            ..long
        };
        assert_eq!(cut.mean_pm_stderr(4), format!("{text}*"));
    }
}
