//! Microstructure of the particle positions (issue #17 item 5): the structure factor at the
//! box's smallest wave numbers, the particle-number fluctuation in sub-boxes of growing size,
//! and the pair distribution for horizontal and vertical separations. A suspension that orders
//! or turns hyperuniform shows `S(k) → 0` as `k → 0` and a number variance below Poisson's in
//! large sub-boxes; a random (Poisson) one has `S(k) = 1` and variance/mean = 1 at every size.
//!
//! All positions are in a periodic cube of edge `L`, gravity along −z.

use rayon::prelude::*;
use std::f64::consts::PI;

/// `S(k) = |Σ_j exp(i k·x_j)|²/N` at `k = 2π m/L` along `axis` (0, 1, 2 = x, y, z).
pub fn structure_factor(positions: &[[f64; 3]], box_len: f64, axis: usize, m: u32) -> f64 {
    let k = 2.0 * PI * f64::from(m) / box_len;
    let (c, s) = positions.iter().fold((0.0, 0.0), |(c, s), x| {
        let (sin, cos) = (k * x[axis]).sin_cos();
        (c + cos, s + sin)
    });
    (c * c + s * s) / positions.len() as f64
}

/// The variance of the particle count in the `q³` cubic sub-boxes of edge `L/q`, over its
/// mean (1 for Poisson statistics).
pub fn number_variance_ratio(positions: &[[f64; 3]], box_len: f64, q: usize) -> f64 {
    let mut counts = vec![0u64; q * q * q];
    let cell = |x: f64| ((x.rem_euclid(box_len) / box_len * q as f64) as usize).min(q - 1);
    for x in positions {
        counts[(cell(x[2]) * q + cell(x[1])) * q + cell(x[0])] += 1;
    }
    let mean = positions.len() as f64 / counts.len() as f64;
    let var = counts
        .iter()
        .map(|&n| (n as f64 - mean).powi(2))
        .sum::<f64>()
        / counts.len() as f64;
    var / mean
}

/// Pair distributions out to `r_max`, in `bins` bins of width `r_max/bins`.
#[derive(Clone, Debug, PartialEq)]
pub struct PairDistribution {
    /// Bin centres.
    pub r: Vec<f64>,
    /// Isotropic `g(r)`.
    pub isotropic: Vec<f64>,
    /// `g` of horizontal separations `r_h = √(Δx² + Δy²)` for pairs in a horizontal slab
    /// `|Δz| < slab/2`.
    pub horizontal: Vec<f64>,
    /// `g` of vertical separations `|Δz|` for pairs in a vertical cylinder `r_h < slab/2`.
    pub vertical: Vec<f64>,
    /// The slab thickness and cylinder diameter.
    pub slab: f64,
}

/// Counts the pair of minimum-image separation `d` (both orders) into the isotropic,
/// horizontal (slab `|Δz| < half`) and vertical (cylinder `r_h < half`) histograms of bin
/// width `dr` out to `r_max`.
fn count_pair(d: [f64; 3], r_max: f64, dr: f64, half: f64, [iso, hor, ver]: [&mut [u64]; 3]) {
    let bins = iso.len();
    let rh = d[0].hypot(d[1]);
    let r = rh.hypot(d[2]);
    let bin = |v: f64| ((v / dr) as usize).min(bins);
    if r < r_max {
        iso[bin(r)] += 2;
    }
    if d[2].abs() < half && rh < r_max {
        hor[bin(rh)] += 2;
    }
    if rh < half && d[2].abs() < r_max {
        ver[bin(d[2].abs())] += 2;
    }
}

/// The pair distributions of `positions` (minimum-image separations), normalised by the pair
/// count an ideal gas of the same density would have in each bin's region. `r_max` must not
/// exceed `L/2`. A cell list keeps it `O(N · neighbours)`.
pub fn pair_distribution(
    positions: &[[f64; 3]],
    box_len: f64,
    r_max: f64,
    bins: usize,
    slab: f64,
) -> PairDistribution {
    assert!(r_max <= 0.5 * box_len && bins > 0 && slab > 0.0);
    let n = positions.len();
    let dr = r_max / bins as f64;
    let reach = r_max.max(0.5 * slab);
    // cells of half the reach, so that the 5³ cells visited cover 2.5³ reaches³ (not 3³)
    const SUB: usize = 2;
    let cells = ((box_len / reach * SUB as f64).floor() as usize).max(1);
    let cell_of =
        |x: f64| ((x.rem_euclid(box_len) / box_len * cells as f64) as usize).min(cells - 1);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); cells * cells * cells];
    for (j, x) in positions.iter().enumerate() {
        members[(cell_of(x[2]) * cells + cell_of(x[1])) * cells + cell_of(x[0])].push(j);
    }
    let half = 0.5 * slab;
    // the minimum image `d − L·round(d/L)` for |d| < L, where round(d/L) is −1, 0 or 1: the
    // same bits without a library call per component (a tenth of a paper-size run's end)
    let image = |d: f64| {
        let q = d / box_len;
        if q >= 0.5 {
            d - box_len
        } else if q <= -0.5 {
            d + box_len
        } else {
            d
        }
    };
    // with fewer than 2·SUB + 1 cells per side every pair is visited through every cell
    let all = cells < 2 * SUB + 1;
    let offsets: Vec<isize> = if !all {
        (-(SUB as isize)..=SUB as isize).collect()
    } else {
        (0..cells as isize).collect()
    };
    // every counted pair has r_h and |Δz| below `reach`: the others are skipped before the
    // square roots, with a margin far above hypot's rounding, so the counts are those of the
    // full test
    let reach_h2 = reach * reach * (1.0 + 1e-9);
    // integer counts per particle, summed over threads: the same for any thread count
    let histogram = || (vec![0u64; bins], vec![0u64; bins], vec![0u64; bins]);
    let (iso, hor, ver) = positions
        .par_iter()
        .enumerate()
        .fold(histogram, |(mut iso, mut hor, mut ver), (i, xi)| {
            let c = [cell_of(xi[0]), cell_of(xi[1]), cell_of(xi[2])];
            for &oz in &offsets {
                for &oy in &offsets {
                    for &ox in &offsets {
                        let w = |c: usize, o: isize| {
                            if !all {
                                (c as isize + o).rem_euclid(cells as isize) as usize
                            } else {
                                o as usize
                            }
                        };
                        let cell = (w(c[2], oz) * cells + w(c[1], oy)) * cells + w(c[0], ox);
                        for &j in &members[cell] {
                            if j <= i {
                                continue;
                            }
                            let xj = &positions[j];
                            let dz = image(xj[2] - xi[2]);
                            if dz.abs() >= reach {
                                continue;
                            }
                            let d = [image(xj[0] - xi[0]), image(xj[1] - xi[1]), dz];
                            if d[0] * d[0] + d[1] * d[1] > reach_h2 {
                                continue;
                            }
                            count_pair(d, r_max, dr, half, [&mut iso, &mut hor, &mut ver]);
                        }
                    }
                }
            }
            (iso, hor, ver)
        })
        .reduce(histogram, |mut a, b| {
            for (x, y) in [(&mut a.0, &b.0), (&mut a.1, &b.1), (&mut a.2, &b.2)] {
                for (u, v) in x.iter_mut().zip(y) {
                    *u += v;
                }
            }
            a
        });
    // ideal-gas pairs per particle in each region: density × volume
    let density = n as f64 / box_len.powi(3);
    let norm = |count: &[u64], volume: &dyn Fn(f64, f64) -> f64| -> Vec<f64> {
        (0..bins)
            .map(|b| {
                let (a, e) = (b as f64 * dr, (b + 1) as f64 * dr);
                count[b] as f64 / (n as f64 * density * volume(a, e))
            })
            .collect()
    };
    PairDistribution {
        r: (0..bins).map(|b| (b as f64 + 0.5) * dr).collect(),
        isotropic: norm(&iso, &|a, e| 4.0 / 3.0 * PI * (e.powi(3) - a.powi(3))),
        horizontal: norm(&hor, &|a, e| PI * (e * e - a * a) * slab),
        vertical: norm(&ver, &|a, e| 2.0 * (e - a) * PI * half * half),
        slab,
    }
}

/// Sub-box subdivisions reported (edges `L/q`).
pub const SUBDIVISIONS: [usize; 5] = [2, 4, 5, 10, 25];

/// The subdivisions reported for `n` particles: those with at least two particles per
/// sub-box on average.
pub fn subdivisions(n: usize) -> Vec<usize> {
    SUBDIVISIONS
        .into_iter()
        .filter(|&q| n as f64 / (q * q * q) as f64 >= 2.0)
        .collect()
}

/// Start of the comment line of `pair_distribution.csv` that gives its slab thickness (one
/// separation `n^{-1/3} L`), followed by the value.
pub const SLAB_COMMENT: &str = "# slab thickness ";

/// Prefix of the sub-box number variance's names, followed by the subdivision `q`.
pub const VARIANCE_PREFIX: &str = "number_variance_over_poisson_q";

/// Header of the microstructure time series of `n` particles (`microstructure_series.csv`):
/// time, `S(2π/L)` along x, y, z, and the number variance over Poisson per subdivision.
pub fn series_header(n: usize) -> String {
    let mut h = String::from("t_over_tau_s,s_k1_x,s_k1_y,s_k1_z");
    for q in subdivisions(n) {
        h.push_str(&format!(",{VARIANCE_PREFIX}{q}"));
    }
    h
}

/// One line of that series at time `t` (in τ_s).
pub fn series_line(t: f64, positions: &[[f64; 3]], box_len: f64) -> String {
    let mut line = format!("{t}");
    for axis in 0..3 {
        line.push_str(&format!(
            ",{}",
            structure_factor(positions, box_len, axis, 1)
        ));
    }
    for q in subdivisions(positions.len()) {
        line.push_str(&format!(
            ",{}",
            number_variance_ratio(positions, box_len, q)
        ));
    }
    line
}

/// The microstructure of one set of positions as CSV text: `S(k)` at `m = 1, 2` along x, y, z;
/// the number variance over Poisson for each subdivision with at least two particles per
/// sub-box on average; and the pair distributions out to `min(L/2, 5 separations)` with a slab
/// of one separation `n^{−1/3}`.
pub fn microstructure_csv(positions: &[[f64; 3]], box_len: f64) -> (String, String) {
    let n = positions.len();
    let mut summary = String::from("quantity,value\n");
    for m in [1, 2] {
        for (axis, name) in ["x", "y", "z"].iter().enumerate() {
            summary.push_str(&format!(
                "s_k{m}_{name},{}\n",
                structure_factor(positions, box_len, axis, m)
            ));
        }
    }
    for q in subdivisions(n) {
        summary.push_str(&format!(
            "{VARIANCE_PREFIX}{q},{}\n",
            number_variance_ratio(positions, box_len, q)
        ));
    }
    let separation = box_len / (n as f64).cbrt();
    let r_max = (0.5 * box_len).min(5.0 * separation);
    let g = pair_distribution(positions, box_len, r_max, 50, separation);
    let mut pairs = format!(
        "r,g,g_horizontal,g_vertical\n{SLAB_COMMENT}{} (one separation n^(-1/3))\n",
        g.slab
    );
    for b in 0..g.r.len() {
        pairs.push_str(&format!(
            "{},{},{},{}\n",
            g.r[b], g.isotropic[b], g.horizontal[b], g.vertical[b]
        ));
    }
    (summary, pairs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64;

    fn random(n: usize, l: f64, seed: u64) -> Vec<[f64; 3]> {
        let mut rng = Pcg64::seed_from_u64(seed);
        (0..n)
            .map(|_| std::array::from_fn(|_| rng.random::<f64>() * l))
            .collect()
    }

    /// Poisson positions: S(k) = 1 and variance/mean = 1 (each to a few standard errors),
    /// g = 1 in every bin; a simple cubic lattice: S = 0 at the box wave numbers, the variance
    /// vanishes for sub-boxes that hold whole lattice planes, g = 0 inside the spacing.
    #[test]
    fn poisson_and_lattice_limits() {
        let l = 20.0;
        let mut s_mean = 0.0;
        let mut v_mean = 0.0;
        let trials = 40;
        for seed in 0..trials {
            let x = random(4000, l, seed);
            s_mean += structure_factor(&x, l, 2, 1) / trials as f64;
            v_mean += number_variance_ratio(&x, l, 5) / trials as f64;
        }
        // S(k) of Poisson points is exponential with mean 1: standard error 1/√40 = 0.16
        assert!((s_mean - 1.0).abs() < 0.5, "{s_mean}");
        // the variance ratio of 125 boxes has a relative standard error √(2/125)/√40 = 0.02
        assert!((v_mean - 1.0).abs() < 0.08, "{v_mean}");
        let x = random(20000, l, 99);
        let g = pair_distribution(&x, l, 5.0, 10, 2.0);
        for k in 2..10 {
            for v in [g.isotropic[k], g.horizontal[k], g.vertical[k]] {
                assert!((v - 1.0).abs() < 0.1, "bin {k}: {g:?}");
            }
        }
        // simple cubic, spacing 1, 20³ points
        let lattice: Vec<[f64; 3]> = (0..8000)
            .map(|i| {
                [
                    (i % 20) as f64 + 0.5,
                    ((i / 20) % 20) as f64 + 0.5,
                    (i / 400) as f64 + 0.5,
                ]
            })
            .collect();
        for axis in 0..3 {
            assert!(structure_factor(&lattice, l, axis, 1) < 1e-20);
        }
        assert!(number_variance_ratio(&lattice, l, 5) < 1e-20);
        let g = pair_distribution(&lattice, l, 3.0, 30, 0.5);
        // nothing closer than one spacing; the six nearest neighbours at r = 1
        assert!(g.isotropic[..9].iter().all(|&v| v == 0.0));
        assert!(g.isotropic[9] + g.isotropic[10] > 1.0);
        // brute force over all pairs gives the same isotropic counts
        let brute = {
            let mut c = vec![0u64; 30];
            for i in 0..lattice.len() {
                for j in i + 1..lattice.len() {
                    let d: Vec<f64> = (0..3)
                        .map(|a| {
                            let d = lattice[j][a] - lattice[i][a];
                            d - l * (d / l).round()
                        })
                        .collect();
                    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                    if r < 3.0 {
                        c[((r / 0.1) as usize).min(29)] += 2;
                    }
                }
            }
            c
        };
        let density = 8000.0 / l.powi(3);
        for b in 0..30 {
            let (a, e) = (b as f64 * 0.1, (b + 1) as f64 * 0.1);
            let ideal = 8000.0 * density * 4.0 / 3.0 * PI * (e.powi(3) - a.powi(3));
            assert!(
                (g.isotropic[b] - brute[b] as f64 / ideal).abs() < 1e-12,
                "bin {b}"
            );
        }
    }

    /// The cell list, the pruning before the square roots and the threads count exactly the
    /// pairs of the direct sum over all pairs (two cells per side and more; a slab wider than r_max).
    #[test]
    fn pair_counts_are_those_of_the_direct_sum() {
        let l = 20.0;
        let x = random(1500, l, 11);
        for (r_max, slab) in [(4.0, 1.5), (2.0, 6.0), (9.5, 0.7)] {
            let bins = 16;
            let g = pair_distribution(&x, l, r_max, bins, slab);
            let (half, dr) = (0.5 * slab, r_max / bins as f64);
            let image = |d: f64| d - l * (d / l).round();
            let (mut iso, mut hor, mut ver) =
                (vec![0u64; bins], vec![0u64; bins], vec![0u64; bins]);
            for i in 0..x.len() {
                for j in i + 1..x.len() {
                    let d = [0, 1, 2].map(|a| image(x[j][a] - x[i][a]));
                    count_pair(d, r_max, dr, half, [&mut iso, &mut hor, &mut ver]);
                }
            }
            let n = x.len() as f64;
            let density = n / l.powi(3);
            for b in 0..bins {
                let (a, e) = (b as f64 * dr, (b + 1) as f64 * dr);
                let shell = 4.0 / 3.0 * PI * (e.powi(3) - a.powi(3));
                let ring = PI * (e * e - a * a) * slab;
                let tube = 2.0 * (e - a) * PI * half * half;
                assert_eq!(
                    g.isotropic[b],
                    iso[b] as f64 / (n * density * shell),
                    "{r_max} {b}"
                );
                assert_eq!(
                    g.horizontal[b],
                    hor[b] as f64 / (n * density * ring),
                    "{r_max} {b}"
                );
                assert_eq!(
                    g.vertical[b],
                    ver[b] as f64 / (n * density * tube),
                    "{r_max} {b}"
                );
            }
        }
    }
}
