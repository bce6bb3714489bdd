//! Long-term statistics of a run over its averaging window: the means of the sampled
//! quantities with block-averaging standard errors ([`super::series`]) and the time-averaged
//! correlation of δV_∥ ([`super::correlation`]), accumulated sample by sample so that a
//! checkpoint can carry them.

use super::correlation::{cell_means, correlation_sums, first_zero, normalised, separation};
use super::series::{block_average, SeriesEstimate};
use super::{frame_velocities, FrameVelocities, Snapshot};
use crate::coupling::CoupledSystem;
use serde::Serialize;

/// Means over the window, each with its uncertainty.
#[derive(Clone, Debug, Serialize)]
pub struct WindowStatistics {
    /// Start of the window in Stokes times.
    pub from_stokes: f64,
    /// `⟨V_∥⟩/V_t`.
    pub v_par_over_vt: SeriesEstimate,
    /// `⟨V_⊥⟩/V_t`.
    pub v_perp_over_vt: SeriesEstimate,
    /// `ΔV_∥/V_t`.
    pub dv_par_over_vt: SeriesEstimate,
    /// `ΔV_⊥/V_t`.
    pub dv_perp_over_vt: SeriesEstimate,
    /// `ΔV_∥/⟨V_∥⟩` (per sample, then averaged).
    pub dv_par_over_v_par: SeriesEstimate,
    /// `ΔV_⊥/⟨V_∥⟩`.
    pub dv_perp_over_v_par: SeriesEstimate,
    /// The correlation of δV_∥, if any sample was accumulated.
    pub correlation: Option<CorrelationSummary>,
}

impl WindowStatistics {
    /// The statistics of the samples at or after step `from_step` (`steps_per_stokes` converts
    /// to Stokes times).
    pub fn new(
        samples: &[Snapshot],
        from_step: u64,
        steps_per_stokes: f64,
        v_t: f64,
        correlation: Option<CorrelationSummary>,
    ) -> Self {
        let inside: Vec<&Snapshot> = samples.iter().filter(|s| s.step >= from_step).collect();
        let series = |f: &dyn Fn(&Snapshot) -> f64| {
            block_average(&inside.iter().map(|s| f(s)).collect::<Vec<f64>>())
        };
        Self {
            from_stokes: from_step as f64 / steps_per_stokes,
            v_par_over_vt: series(&|s| s.v_par / v_t),
            v_perp_over_vt: series(&|s| s.v_perp / v_t),
            dv_par_over_vt: series(&|s| s.dv_par / v_t),
            dv_perp_over_vt: series(&|s| s.dv_perp / v_t),
            dv_par_over_v_par: series(&|s| s.dv_par / s.v_par),
            dv_perp_over_v_par: series(&|s| s.dv_perp / s.v_par),
            correlation,
        }
    }
}

/// The time-averaged correlation of δV_∥ and its first zeros.
#[derive(Clone, Debug, Serialize)]
pub struct CorrelationSummary {
    /// Samples averaged.
    pub samples: u64,
    /// `r_p φ^{−1/3}` in grid spacings.
    pub separation: f64,
    /// `C(r)` along x and y (pooled), `r = 0 … L/2` spacings.
    pub horizontal: Vec<f64>,
    /// `C(r)` along gravity.
    pub vertical: Vec<f64>,
    /// First zero of the horizontal correlation over the separation.
    pub xi_horizontal_over_separation: Option<f64>,
    /// First zero of the vertical correlation over the separation.
    pub xi_vertical_over_separation: Option<f64>,
}

/// Sums of the δV_∥ correlation over samples.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CorrelationAccumulator {
    /// Samples added.
    pub samples: u64,
    /// `(Σ products, Σ pairs)` per offset, x and y pooled.
    pub horizontal: Vec<(f64, f64)>,
    /// The same along gravity (z).
    pub vertical: Vec<(f64, f64)>,
}

fn add_into(acc: &mut Vec<(f64, f64)>, sums: &[(f64, f64)]) {
    if acc.is_empty() {
        acc.resize(sums.len(), (0.0, 0.0));
    }
    for (a, s) in acc.iter_mut().zip(sums) {
        a.0 += s.0;
        a.1 += s.1;
    }
}

impl CorrelationAccumulator {
    /// Adds the current state (fluctuations about the mean in the zero-volume-flux frame).
    pub fn add(&mut self, system: &CoupledSystem) {
        let par = frame_velocities(system).par;
        let p = &system.particles;
        let mean = par.iter().sum::<f64>() / par.len().max(1) as f64;
        let delta: Vec<f64> = par.iter().map(|v| v - mean).collect();
        let positions: Vec<[f64; 3]> = (0..p.len()).map(|k| p.position(k)).collect();
        let n = system.fluid.grid().n()[0];
        let (field, occupied) = cell_means(&positions, &delta, n);
        for axis in [0, 1] {
            add_into(
                &mut self.horizontal,
                &correlation_sums(&field, &occupied, n, axis),
            );
        }
        add_into(
            &mut self.vertical,
            &correlation_sums(&field, &occupied, n, 2),
        );
        self.samples += 1;
    }

    /// The summary (`None` before the first sample).
    pub fn summary(&self, r_p: f64, phi: f64) -> Option<CorrelationSummary> {
        if self.samples == 0 {
            return None;
        }
        let sep = separation(r_p, phi);
        let (h, v) = (normalised(&self.horizontal), normalised(&self.vertical));
        Some(CorrelationSummary {
            samples: self.samples,
            separation: sep,
            xi_horizontal_over_separation: first_zero(&h).map(|r| r / sep),
            xi_vertical_over_separation: first_zero(&v).map(|r| r / sep),
            horizontal: h,
            vertical: v,
        })
    }

    /// As named arrays of doubles (for checkpoints).
    pub fn to_arrays(&self) -> Vec<(String, Vec<f64>)> {
        let flat = |v: &[(f64, f64)]| v.iter().flat_map(|&(a, b)| [a, b]).collect::<Vec<f64>>();
        vec![
            ("correlation_samples".into(), vec![self.samples as f64]),
            ("correlation_horizontal".into(), flat(&self.horizontal)),
            ("correlation_vertical".into(), flat(&self.vertical)),
        ]
    }

    /// From the arrays of [`Self::to_arrays`] (missing arrays: empty).
    pub fn from_arrays(arrays: &[(String, Vec<f64>)]) -> Self {
        let get = |name: &str| {
            arrays
                .iter()
                .find(|(k, _)| k == name)
                .map_or(Vec::new(), |(_, v)| v.clone())
        };
        let pairs = |v: Vec<f64>| v.chunks_exact(2).map(|c| (c[0], c[1])).collect();
        Self {
            samples: get("correlation_samples").first().map_or(0, |&s| s as u64),
            horizontal: pairs(get("correlation_horizontal")),
            vertical: pairs(get("correlation_vertical")),
        }
    }
}

/// Range of the histograms, in units of `V_t` (velocities) or `⟨V_∥⟩` (fluctuations).
pub const HISTOGRAM_RANGE: (f64, f64) = (-3.0, 3.0);
/// Bins of the histograms.
pub const HISTOGRAM_BINS: usize = 120;
/// Names of the histogrammed quantities.
pub const HISTOGRAMS: [&str; 4] = [
    "v_par_over_vt",
    "v_perp_over_vt",
    "dv_par_over_v_par",
    "dv_perp_over_v_par",
];

/// Histograms of the particle velocities over the samples of the window (Fig. 3): `V_∥/V_t`,
/// `V_⊥/V_t` (x and y pooled) and the fluctuations `δV/⟨V_∥⟩`, zero-volume-flux frame; values
/// outside [`HISTOGRAM_RANGE`] are counted apart.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HistogramAccumulator {
    /// Counts per quantity of [`HISTOGRAMS`]: the bins, then below and above the range.
    pub counts: Vec<Vec<f64>>,
}

impl HistogramAccumulator {
    /// Adds the current velocities.
    pub fn add(&mut self, system: &CoupledSystem, v_t: f64) {
        if self.counts.is_empty() {
            self.counts = vec![vec![0.0; HISTOGRAM_BINS + 2]; HISTOGRAMS.len()];
        }
        let FrameVelocities { par, horizontal } = frame_velocities(system);
        let n = par.len();
        let mean_par = par.iter().sum::<f64>() / n.max(1) as f64;
        // δV_⊥ about the pooled horizontal mean, as ΔV_⊥ of `snapshot`
        let mean_perp = horizontal.iter().flatten().sum::<f64>() / (2 * n).max(1) as f64;
        let (lo, hi) = HISTOGRAM_RANGE;
        let width = (hi - lo) / HISTOGRAM_BINS as f64;
        let mut put = |q: usize, x: f64| {
            let c = &mut self.counts[q];
            if x < lo {
                c[HISTOGRAM_BINS] += 1.0;
            } else if x >= hi || x.is_nan() {
                c[HISTOGRAM_BINS + 1] += 1.0;
            } else {
                c[(((x - lo) / width) as usize).min(HISTOGRAM_BINS - 1)] += 1.0;
            }
        };
        for k in 0..n {
            put(0, par[k] / v_t);
            put(2, (par[k] - mean_par) / mean_par);
            for a in 0..2 {
                put(1, horizontal[a][k] / v_t);
                put(3, (horizontal[a][k] - mean_perp) / mean_par);
            }
        }
    }

    /// Probability densities per bin (`None` before the first sample): rows of
    /// `(bin start, bin end, density of each quantity)`.
    pub fn densities(&self) -> Option<Vec<(f64, f64, [f64; 4])>> {
        if self.counts.is_empty() {
            return None;
        }
        let (lo, hi) = HISTOGRAM_RANGE;
        let width = (hi - lo) / HISTOGRAM_BINS as f64;
        let totals: Vec<f64> = self.counts.iter().map(|c| c.iter().sum::<f64>()).collect();
        Some(
            (0..HISTOGRAM_BINS)
                .map(|b| {
                    let x0 = lo + b as f64 * width;
                    let d =
                        std::array::from_fn(|q| self.counts[q][b] / (totals[q].max(1.0) * width));
                    (x0, x0 + width, d)
                })
                .collect(),
        )
    }

    /// As named arrays (for checkpoints).
    pub fn to_arrays(&self) -> Vec<(String, Vec<f64>)> {
        self.counts
            .iter()
            .zip(HISTOGRAMS)
            .map(|(c, name)| (format!("histogram_{name}"), c.clone()))
            .collect()
    }

    /// From the arrays of [`Self::to_arrays`] (none: empty); arrays of the wrong length are
    /// an error.
    pub fn from_arrays(arrays: &[(String, Vec<f64>)]) -> Result<Self, String> {
        let counts: Vec<Vec<f64>> = HISTOGRAMS
            .iter()
            .filter_map(|name| {
                arrays
                    .iter()
                    .find(|(k, _)| *k == format!("histogram_{name}"))
                    .map(|(_, v)| v.clone())
            })
            .collect();
        if counts.is_empty() {
            return Ok(Self::default());
        }
        if counts.len() != HISTOGRAMS.len() || counts.iter().any(|c| c.len() != HISTOGRAM_BINS + 2)
        {
            return Err("the histogram accumulators have the wrong shape".to_string());
        }
        Ok(Self { counts })
    }
}
