//! The spatial correlation of the particle velocity fluctuations (Figs. 10, 14) and the
//! correlation length ξ.
//!
//! Reading (S1): the fluctuation `δV_∥ = V_∥ − ⟨V_∥⟩` is mapped on the cells of the lattice as
//! the mean over the particles in each unit cell `[i, i+1)³` (the paper's Fig. 2 shows the
//! particle velocity "mapped on an Eulerian grid"). Along a direction `e` the correlation is
//! `C(r) = ⟨δV(x) δV(x + r e)⟩ / ⟨δV²⟩`, averaged over all pairs of occupied cells at that
//! periodic offset, `r = 0 … L/2` in grid spacings; `C(0) = 1`. The horizontal correlation pools
//! x and y. ξ is the first zero crossing of `C`, linearly interpolated, reported in units of the
//! interparticle separation `r_p φ^{−1/3}` (the spec's unit; validation note 0.6 on its sign).
//! The correlation of the velocity fluctuations and its zero crossing as a correlation
//! length follow Segrè, Herbolzheimer & Chaikin (Phys. Rev. Lett. 79, 2574, 1997), which the
//! spec's Figs. 10 and 14 compare with.

/// Cell averages of `values` at `positions` (lattice units, in `[0, L)`) on an `n³` box:
/// `(mean per cell, whether the cell holds a particle)`, cell index `(z·n + y)·n + x`.
pub fn cell_means(positions: &[[f64; 3]], values: &[f64], n: usize) -> (Vec<f64>, Vec<bool>) {
    let mut sum = vec![0.0; n * n * n];
    let mut count = vec![0u32; n * n * n];
    for (x, &v) in positions.iter().zip(values) {
        let c = x.map(|c| (c as usize).min(n - 1));
        let i = (c[2] * n + c[1]) * n + c[0];
        sum[i] += v;
        count[i] += 1;
    }
    let occupied: Vec<bool> = count.iter().map(|&c| c > 0).collect();
    let mean = sum
        .iter()
        .zip(&count)
        .map(|(s, &c)| if c > 0 { s / c as f64 } else { 0.0 })
        .collect();
    (mean, occupied)
}

/// Unnormalised sums of the correlation along `axis` (0, 1, 2): for each offset `r` in
/// `0..=n/2`, `(Σ δV(x)δV(x + r e), number of pairs)` over pairs of occupied cells.
pub fn correlation_sums(
    field: &[f64],
    occupied: &[bool],
    n: usize,
    axis: usize,
) -> Vec<(f64, f64)> {
    let stride = [1, n, n * n][axis];
    let coord = |i: usize| (i / stride) % n;
    (0..=n / 2)
        .map(|r| {
            let (mut s, mut pairs) = (0.0, 0.0);
            for i in 0..field.len() {
                if !occupied[i] {
                    continue;
                }
                let c = coord(i);
                let j = i - c * stride + ((c + r) % n) * stride;
                if occupied[j] {
                    s += field[i] * field[j];
                    pairs += 1.0;
                }
            }
            (s, pairs)
        })
        .collect()
}

/// `C(r)` from accumulated sums: `(Σ products / pairs) / (value at r = 0)`.
pub fn normalised(sums: &[(f64, f64)]) -> Vec<f64> {
    let c0 = sums[0].0 / sums[0].1;
    sums.iter().map(|&(s, p)| s / p / c0).collect()
}

/// First zero crossing of `c` (at unit spacing), linearly interpolated; `None` if `c` stays
/// positive.
pub fn first_zero(c: &[f64]) -> Option<f64> {
    c.windows(2)
        .enumerate()
        .find_map(|(r, w)| (w[0] > 0.0 && w[1] <= 0.0).then(|| r as f64 + w[0] / (w[0] - w[1])))
}

/// The interparticle separation `r_p φ^{−1/3}`.
pub fn separation(r_p: f64, phi: f64) -> f64 {
    r_p / phi.cbrt()
}
