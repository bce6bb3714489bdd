//! Long-term statistics of a run over its averaging window: the means of the sampled
//! quantities with block-averaging standard errors ([`super::series`]) and the time-averaged
//! correlation of δV_∥ ([`super::correlation`]), accumulated sample by sample so that a
//! checkpoint can carry them.

use super::correlation::{cell_means, correlation_sums, first_zero, normalised, separation};
use super::series::{block_average, SeriesEstimate};
use super::{FrameVelocities, Snapshot};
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

/// The sampled series of a window, one value per sample, all in one velocity unit.
#[derive(Clone, Debug, Default)]
pub struct WindowSeries {
    /// `⟨V_∥⟩`.
    pub v_par: Vec<f64>,
    /// `⟨V_⊥⟩`.
    pub v_perp: Vec<f64>,
    /// `ΔV_∥`.
    pub dv_par: Vec<f64>,
    /// `ΔV_⊥`.
    pub dv_perp: Vec<f64>,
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
        let column = |f: fn(&Snapshot) -> f64| inside.iter().map(|s| f(s)).collect();
        let series = WindowSeries {
            v_par: column(|s| s.v_par),
            v_perp: column(|s| s.v_perp),
            dv_par: column(|s| s.dv_par),
            dv_perp: column(|s| s.dv_perp),
        };
        Self::from_series(
            from_step as f64 / steps_per_stokes,
            &series,
            v_t,
            correlation,
        )
    }

    /// The statistics of a window's series (in units in which the terminal velocity is `v_t`:
    /// the lattice's, or 1 for series already over `V_t`), the window starting at `from_stokes`.
    pub fn from_series(
        from_stokes: f64,
        series: &WindowSeries,
        v_t: f64,
        correlation: Option<CorrelationSummary>,
    ) -> Self {
        let over_vt = |x: &[f64]| block_average(&x.iter().map(|v| v / v_t).collect::<Vec<f64>>());
        let over_v_par = |x: &[f64]| {
            block_average(
                &x.iter()
                    .zip(&series.v_par)
                    .map(|(d, v)| d / v)
                    .collect::<Vec<f64>>(),
            )
        };
        Self {
            from_stokes,
            v_par_over_vt: over_vt(&series.v_par),
            v_perp_over_vt: over_vt(&series.v_perp),
            dv_par_over_vt: over_vt(&series.dv_par),
            dv_perp_over_vt: over_vt(&series.dv_perp),
            dv_par_over_v_par: over_v_par(&series.dv_par),
            dv_perp_over_v_par: over_v_par(&series.dv_perp),
            correlation,
        }
    }

    /// The six estimates with their names (as in the summary).
    pub fn estimates(&self) -> [(&'static str, &SeriesEstimate); 6] {
        [
            ("v_par_over_vt", &self.v_par_over_vt),
            ("v_perp_over_vt", &self.v_perp_over_vt),
            ("dv_par_over_vt", &self.dv_par_over_vt),
            ("dv_perp_over_vt", &self.dv_perp_over_vt),
            ("dv_par_over_v_par", &self.dv_par_over_v_par),
            ("dv_perp_over_v_par", &self.dv_perp_over_v_par),
        ]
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
    /// Adds the current state (fluctuations about the mean in the zero-volume-flux frame;
    /// `velocities` are [`super::frame_velocities`] of `system` now).
    pub fn add(&mut self, system: &CoupledSystem, velocities: &FrameVelocities) {
        let par = &velocities.par;
        let p = &system.particles;
        let mean = par.iter().sum::<f64>() / par.len().max(1) as f64;
        let delta: Vec<f64> = par.iter().map(|v| v - mean).collect();
        let positions: Vec<[f64; 3]> = (0..p.len()).map(|k| p.position(k)).collect();
        let n = system.fluid.grid().n()[0];
        // the correlation is taken on the cases' cubic boxes
        let (field, occupied) = cell_means(&positions, &delta, [n; 3]);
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

    /// From the arrays of [`Self::to_arrays`] (missing arrays: empty). An array of odd length,
    /// or horizontal and vertical sums of different lengths, is an error.
    pub fn from_arrays(arrays: &[(String, Vec<f64>)]) -> Result<Self, String> {
        let get = |name: &str| {
            arrays
                .iter()
                .find(|(k, _)| k == name)
                .map_or(&[][..], |(_, v)| v.as_slice())
        };
        let pairs = |name: &str| -> Result<Vec<(f64, f64)>, String> {
            let v = get(name);
            if v.len() % 2 != 0 {
                return Err(format!(
                    "the correlation accumulator {name} has odd length {} (pairs of sums expected)",
                    v.len()
                ));
            }
            Ok(v.chunks_exact(2).map(|c| (c[0], c[1])).collect())
        };
        let horizontal = pairs("correlation_horizontal")?;
        let vertical = pairs("correlation_vertical")?;
        if horizontal.len() != vertical.len() {
            return Err(format!(
                "the correlation accumulators have {} horizontal and {} vertical offsets (the same number expected)",
                horizontal.len(),
                vertical.len()
            ));
        }
        Ok(Self {
            samples: get("correlation_samples").first().map_or(0, |&s| s as u64),
            horizontal,
            vertical,
        })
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
    /// Adds the current velocities ([`super::frame_velocities`] of the system).
    pub fn add(&mut self, velocities: &FrameVelocities, v_t: f64) {
        if self.counts.is_empty() {
            self.counts = vec![vec![0.0; HISTOGRAM_BINS + 2]; HISTOGRAMS.len()];
        }
        let FrameVelocities {
            par, horizontal, ..
        } = velocities;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coupling::CouplingOptions;
    use crate::fluid::{FluidLattice, Grid, SchemeParams, YBoundary};
    use crate::particles::{ClosureOptions, ParticleModel, Particles, SpherePhysics};
    use crate::statistics::frame_velocities;
    use crate::statistics::zero_volume_flux_frame;
    use std::f64::consts::PI;

    /// Cells per side of the test box.
    const N: usize = 4;

    /// A fluid at rest on a periodic `N³` box with particles of diameter 1 (`V_p = π/6`) at
    /// `positions`, moving with `velocities`.
    fn system(positions: &[[f64; 3]], velocities: &[[f64; 3]]) -> CoupledSystem {
        let params = SchemeParams::paper(1.0 / 6.0);
        let fluid =
            FluidLattice::new(Grid::periodic_box([N; 3]), params, YBoundary::Periodic).unwrap();
        let mut particles = Particles::at_rest(positions, [N as f64; 3]);
        for (k, v) in velocities.iter().enumerate() {
            for a in 0..3 {
                particles.v[a][k] = v[a];
            }
        }
        let model = ParticleModel {
            sphere: SpherePhysics {
                d: 1.0,
                rho_p: 2.0,
                rho_l: 1.0,
                nu: 1.0 / 6.0,
            },
            g: [0.0, 0.0, -1e-5],
            phi_domain: 0.01,
            options: ClosureOptions::default(),
        };
        CoupledSystem::new(fluid, particles, model, CouplingOptions::default())
    }

    const V_T: f64 = 0.5;
    const VX: [f64; 5] = [0.104, -0.316, 0.212, -1.7, 1.7];
    const VY: [f64; 5] = [0.073, -0.131, 0.592, -0.794, 0.26];
    const VZ: [f64; 5] = [-0.5, -0.5, -1.0, -0.25, -2.0];

    /// Five particles, Σ v_x = Σ v_y = 0 and Σ v_z = −4.25: the frame is
    /// `U = (0, 0, (π/6)(−4.25)/4³) ≈ (0, 0, −0.034770)`, so `V_∥ = −v_z + U_z`
    /// ≈ (0.46523, 0.46523, 0.96523, 0.21523, 1.96523), `⟨V_∥⟩ = 0.85 + U_z ≈ 0.815230`, and
    /// the horizontal velocities are unchanged with mean 0.
    fn histogram_system(vx0: f64) -> CoupledSystem {
        let positions: Vec<[f64; 3]> = (0..5).map(|k| [0.5 + k as f64 * 0.7, 1.5, 2.5]).collect();
        let mut velocities: Vec<[f64; 3]> = (0..5).map(|k| [VX[k], VY[k], VZ[k]]).collect();
        velocities[0][0] = vx0;
        system(&positions, &velocities)
    }

    /// The counts of quantity `q` as `(bin, count)` for the non-empty bins, then below, above.
    fn occupied_bins(h: &HistogramAccumulator, q: usize) -> (Vec<(usize, f64)>, f64, f64) {
        let c = &h.counts[q];
        let bins = (0..HISTOGRAM_BINS)
            .filter(|&b| c[b] != 0.0)
            .map(|b| (b, c[b]))
            .collect();
        (bins, c[HISTOGRAM_BINS], c[HISTOGRAM_BINS + 1])
    }

    /// Bin `b` covers `[−3 + 0.05 b, −3 + 0.05 (b + 1))`.
    #[test]
    fn histogram_counts_fall_in_the_hand_computed_bins() {
        let s = histogram_system(VX[0]);
        let frame = zero_volume_flux_frame(&s);
        let u_z = PI / 6.0 * -4.25 / 64.0;
        assert!(frame[0].abs() < 1e-15 && frame[1].abs() < 1e-15);
        assert!((frame[2] - u_z).abs() < 1e-15, "{frame:?}");
        let mut h = HistogramAccumulator::default();
        h.add(&frame_velocities(&s), V_T);
        assert_eq!(h.counts.len(), 4);
        assert!(h.counts.iter().all(|c| c.len() == HISTOGRAM_BINS + 2));
        // V_∥/V_t ≈ 0.93046 (×2), 1.93046, 0.43046, 3.93046 (above)
        assert_eq!(
            occupied_bins(&h, 0),
            (vec![(68, 1.0), (78, 2.0), (98, 1.0)], 0.0, 1.0)
        );
        // V_⊥/V_t: x 0.208, −0.632, 0.424, −3.4 (below), 3.4 (above);
        // y 0.146, −0.262, 1.184, −1.588, 0.52
        assert_eq!(
            occupied_bins(&h, 1),
            (
                vec![
                    (28, 1.0),
                    (47, 1.0),
                    (54, 1.0),
                    (62, 1.0),
                    (64, 1.0),
                    (68, 1.0),
                    (70, 1.0),
                    (83, 1.0)
                ],
                1.0,
                1.0
            )
        );
        // δV_∥/⟨V_∥⟩ = (−v_z − 0.85)/0.815230 ≈ −0.42933 (×2), 0.18400, −0.73599, 1.41065
        assert_eq!(
            occupied_bins(&h, 2),
            (vec![(45, 1.0), (51, 2.0), (63, 1.0), (88, 1.0)], 0.0, 0.0)
        );
        // δV_⊥/⟨V_∥⟩ = v/0.815230: x 0.12757, −0.38762, 0.26005, −2.08531, 2.08531;
        // y 0.08955, −0.16069, 0.72617, −0.97395, 0.31893
        assert_eq!(
            occupied_bins(&h, 3),
            (
                vec![
                    (18, 1.0),
                    (40, 1.0),
                    (52, 1.0),
                    (56, 1.0),
                    (61, 1.0),
                    (62, 1.0),
                    (65, 1.0),
                    (66, 1.0),
                    (74, 1.0),
                    (101, 1.0)
                ],
                0.0,
                0.0
            )
        );

        // the densities integrate to the fraction inside the range
        let width = 6.0 / HISTOGRAM_BINS as f64;
        let d = h.densities().unwrap();
        assert_eq!(d.len(), HISTOGRAM_BINS);
        assert!((d[78].0 - 0.9).abs() < 1e-12 && (d[78].1 - 0.95).abs() < 1e-12);
        assert!((d[78].2[0] - 2.0 / (5.0 * width)).abs() < 1e-9);
        let inside = [4.0 / 5.0, 8.0 / 10.0, 1.0, 1.0];
        for q in 0..4 {
            let integral: f64 = d.iter().map(|(x0, x1, r)| r[q] * (x1 - x0)).sum();
            assert!((integral - inside[q]).abs() < 1e-12, "{q}: {integral}");
        }

        // pooling a second sample doubles the counts, not the densities
        let mut twice = h.clone();
        twice.add(&frame_velocities(&s), V_T);
        for (c2, c1) in twice.counts.iter().zip(&h.counts) {
            assert_eq!(c2, &c1.iter().map(|c| 2.0 * c).collect::<Vec<f64>>());
        }
        assert_eq!(twice.densities(), h.densities());
    }

    /// A NaN velocity is counted above the range, not in the first bin.
    #[test]
    fn histogram_counts_nan_above_the_range() {
        let mut h = HistogramAccumulator::default();
        h.add(&frame_velocities(&histogram_system(f64::NAN)), V_T);
        // U_x, hence every V_x and the pooled horizontal mean, is NaN; so is every V_∥, as
        // `frame_velocities` projects all three components on gravity (NaN · 0 = NaN)
        assert_eq!(occupied_bins(&h, 0), (vec![], 0.0, 5.0));
        assert_eq!(
            occupied_bins(&h, 1),
            (
                vec![(28, 1.0), (54, 1.0), (62, 1.0), (70, 1.0), (83, 1.0)],
                0.0,
                5.0
            )
        );
        assert_eq!(occupied_bins(&h, 2), (vec![], 0.0, 5.0));
        assert_eq!(occupied_bins(&h, 3), (vec![], 0.0, 10.0));
        let d = h.densities().unwrap();
        let integral: f64 = d.iter().map(|(x0, x1, r)| r[3] * (x1 - x0)).sum();
        assert_eq!(integral, 0.0);
    }

    #[test]
    fn histogram_arrays_round_trip_and_reject_wrong_shapes() {
        assert_eq!(HistogramAccumulator::default().densities(), None);
        let mut h = HistogramAccumulator::default();
        h.add(&frame_velocities(&histogram_system(VX[0])), V_T);
        let arrays = h.to_arrays();
        assert_eq!(arrays.len(), 4);
        assert_eq!(arrays[2].0, "histogram_dv_par_over_v_par");
        assert_eq!(HistogramAccumulator::from_arrays(&arrays), Ok(h.clone()));
        assert_eq!(
            HistogramAccumulator::from_arrays(&[]),
            Ok(HistogramAccumulator::default())
        );
        let unrelated = vec![("correlation_samples".to_string(), vec![3.0])];
        assert_eq!(
            HistogramAccumulator::from_arrays(&unrelated),
            Ok(HistogramAccumulator::default())
        );
        let mut short = arrays.clone();
        short[1].1.pop();
        assert!(HistogramAccumulator::from_arrays(&short).is_err());
        let mut long = arrays.clone();
        long[3].1.push(0.0);
        assert!(HistogramAccumulator::from_arrays(&long).is_err());
        assert!(HistogramAccumulator::from_arrays(&arrays[..3]).is_err());
        assert!(HistogramAccumulator::from_arrays(&arrays[1..]).is_err());
    }

    /// Seven particles with `δV_∥ = −v_z − 2`: −1 in cell (0,0,0); 0.5 and 2.5 in (1,0,0)
    /// (mean 1.5); −1.5 in (2,0,0); −2 in (0,1,0); 1 in (0,0,1); 0.5 in (0,0,3).
    fn correlation_system() -> CoupledSystem {
        let cells = [
            ([0.5, 0.5, 0.5], -1.0),
            ([1.2, 0.5, 0.5], 0.5),
            ([1.7, 0.3, 0.8], 2.5),
            ([2.5, 0.5, 0.5], -1.5),
            ([0.5, 1.5, 0.5], -2.0),
            ([0.5, 0.5, 1.5], 1.0),
            ([0.5, 0.5, 3.5], 0.5),
        ];
        let positions: Vec<[f64; 3]> = cells.iter().map(|c| c.0).collect();
        let velocities: Vec<[f64; 3]> = cells.iter().map(|c| [0.0, 0.0, -c.1 - 2.0]).collect();
        system(&positions, &velocities)
    }

    fn assert_sums(got: &[(f64, f64)], want: &[(f64, f64)]) {
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, w) in got.iter().zip(want) {
            assert!(
                (g.0 - w.0).abs() < 1e-12 && g.1 == w.1,
                "{got:?} != {want:?}"
            );
        }
    }

    /// Cell field f: f000 = −1, f100 = 1.5, f200 = −1.5, f010 = −2, f001 = 1, f003 = 0.5.
    /// r = 0: Σ f² = 10.75 over 6 cells, per axis. Along x, r = 1: f000 f100 + f100 f200 =
    /// −3.75 (2 pairs; f200 → (3,0,0) is empty); along y: f000 f010 = 2 (1 pair); along z:
    /// f000 f001 + f003 f000 (periodic) = −1.5 (2 pairs). r = 2: x f000 f200 twice = 3
    /// (2 pairs), y none, z f001 f003 twice = 1 (2 pairs).
    #[test]
    fn correlation_sums_pool_the_hand_computed_cell_means() {
        let s = correlation_system();
        let mut acc = CorrelationAccumulator::default();
        assert!(acc.summary(0.5, 0.125).is_none());
        acc.add(&s, &frame_velocities(&s));
        assert_eq!(acc.samples, 1);
        assert_sums(&acc.horizontal, &[(21.5, 12.0), (-1.75, 3.0), (3.0, 2.0)]);
        assert_sums(&acc.vertical, &[(10.75, 6.0), (-1.5, 2.0), (1.0, 2.0)]);

        let c0 = 10.75 / 6.0;
        let summary = acc.summary(0.5, 0.125).unwrap();
        assert_eq!(summary.samples, 1);
        assert!((summary.separation - 1.0).abs() < 1e-12);
        let close = |a: &[f64], b: &[f64]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
        };
        let h = [1.0, -1.75 / 3.0 / c0, 1.5 / c0];
        let v = [1.0, -0.75 / c0, 0.5 / c0];
        assert!(close(&summary.horizontal, &h), "{:?}", summary.horizontal);
        assert!(close(&summary.vertical, &v), "{:?}", summary.vertical);
        let xi_h = summary.xi_horizontal_over_separation.unwrap();
        let xi_v = summary.xi_vertical_over_separation.unwrap();
        assert!((xi_h - 1.0 / (1.0 - h[1])).abs() < 1e-12, "{xi_h}");
        assert!((xi_v - 1.0 / (1.0 - v[1])).abs() < 1e-12, "{xi_v}");

        // a second sample doubles the sums, not the correlation
        let mut twice = acc.clone();
        twice.add(&s, &frame_velocities(&s));
        assert_eq!(twice.samples, 2);
        assert_sums(&twice.horizontal, &[(43.0, 24.0), (-3.5, 6.0), (6.0, 4.0)]);
        assert_sums(&twice.vertical, &[(21.5, 12.0), (-3.0, 4.0), (2.0, 4.0)]);
        let summary2 = twice.summary(0.5, 0.125).unwrap();
        assert!(close(&summary2.horizontal, &h) && close(&summary2.vertical, &v));
    }

    #[test]
    fn correlation_arrays_round_trip_and_reject_bad_lengths() {
        let mut acc = CorrelationAccumulator::default();
        let s = correlation_system();
        acc.add(&s, &frame_velocities(&s));
        acc.add(&s, &frame_velocities(&s));
        let arrays = acc.to_arrays();
        assert_eq!(arrays[0], ("correlation_samples".to_string(), vec![2.0]));
        assert_eq!(arrays[1].1.len(), 6);
        assert_eq!(
            CorrelationAccumulator::from_arrays(&arrays),
            Ok(acc.clone())
        );
        let empty = CorrelationAccumulator::default();
        assert_eq!(
            CorrelationAccumulator::from_arrays(&empty.to_arrays()),
            Ok(empty.clone())
        );
        assert_eq!(CorrelationAccumulator::from_arrays(&[]), Ok(empty));

        let mut odd = arrays.clone();
        odd[2].1.pop();
        let e = CorrelationAccumulator::from_arrays(&odd).unwrap_err();
        assert!(
            e.contains("correlation_vertical") && e.contains("odd length 5"),
            "{e}"
        );
        let mut unequal = arrays.clone();
        unequal[1].1.truncate(4);
        let e = CorrelationAccumulator::from_arrays(&unequal).unwrap_err();
        assert!(e.contains("2 horizontal and 3 vertical"), "{e}");
        let e = CorrelationAccumulator::from_arrays(&arrays[..2]).unwrap_err();
        assert!(e.contains("3 horizontal and 0 vertical"), "{e}");
    }
}
