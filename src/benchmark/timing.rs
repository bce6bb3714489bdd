//! Repeated timing with medians: the machines are shared and noisy, so every figure is the
//! median over several samples, each long enough to dwarf the clock's resolution.

use serde::Serialize;
use std::time::Instant;

/// The median, minimum and maximum of the per-step times of the samples, in milliseconds.
#[derive(Clone, Debug, Serialize)]
pub struct StepTime {
    /// Median over samples of the mean time per step.
    pub median_ms: f64,
    /// Fastest sample.
    pub min_ms: f64,
    /// Slowest sample.
    pub max_ms: f64,
    /// Steps per sample.
    pub steps_per_sample: usize,
    /// Number of samples.
    pub samples: usize,
}

/// How long and how often to sample.
#[derive(Clone, Copy, Debug)]
pub struct Sampling {
    /// Untimed steps first (page faults, caches, branch predictors).
    pub warmup_steps: usize,
    /// Each sample runs whole multiples of this many steps (e.g. the sort interval, so that
    /// the amortised cost of periodic work is included).
    pub step_multiple: usize,
    /// Seconds each sample should last at least.
    pub min_sample_s: f64,
    /// Number of samples.
    pub samples: usize,
}

/// The median of `values` (mean of the two middle ones for an even count).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Times `step` (one call = one step): warm-up, then a first sample to size the others so each
/// lasts `min_sample_s`, then the samples.
pub fn time_steps(sampling: Sampling, mut step: impl FnMut()) -> StepTime {
    for _ in 0..sampling.warmup_steps {
        step();
    }
    let m = sampling.step_multiple.max(1);
    let start = Instant::now();
    for _ in 0..m {
        step();
    }
    let per_step = start.elapsed().as_secs_f64() / m as f64;
    let blocks = ((sampling.min_sample_s / (per_step * m as f64)).ceil() as usize).max(1);
    let steps = blocks * m;
    let mut per_sample = Vec::with_capacity(sampling.samples);
    for _ in 0..sampling.samples.max(1) {
        let start = Instant::now();
        for _ in 0..steps {
            step();
        }
        per_sample.push(start.elapsed().as_secs_f64() * 1e3 / steps as f64);
    }
    StepTime {
        median_ms: median(&per_sample),
        min_ms: per_sample.iter().copied().fold(f64::INFINITY, f64::min),
        max_ms: per_sample.iter().copied().fold(0.0, f64::max),
        steps_per_sample: steps,
        samples: per_sample.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::median;

    #[test]
    fn medians() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
    }
}
