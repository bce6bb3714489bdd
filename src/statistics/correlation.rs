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

/// Cell averages of `values` at `positions` (lattice units, in `[0, n_a)` along axis a) on a box
/// of `n[0] × n[1] × n[2]` cells: `(mean per cell, whether the cell holds a particle)`, cell
/// index `(z·n_y + y)·n_x + x`.
pub fn cell_means(positions: &[[f64; 3]], values: &[f64], n: [usize; 3]) -> (Vec<f64>, Vec<bool>) {
    let cells = n[0] * n[1] * n[2];
    let mut sum = vec![0.0; cells];
    let mut count = vec![0u32; cells];
    for (x, &v) in positions.iter().zip(values) {
        let c: [usize; 3] = std::array::from_fn(|a| (x[a] as usize).min(n[a] - 1));
        let i = (c[2] * n[1] + c[1]) * n[0] + c[0];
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

#[cfg(test)]
mod tests {
    use super::*;

    /// On a box of 3 × 2 × 4 cells: cell `(x, y, z)` is `(z·2 + y)·3 + x`, two particles in
    /// one cell give their mean, and the far faces are clamped into the last cell.
    #[test]
    fn cell_means_index_boxes_of_any_shape() {
        let positions = [
            [2.5, 1.5, 3.5],
            [0.2, 0.1, 1.9],
            [0.7, 0.9, 1.0],
            [3.0, 2.0, 4.0],
        ];
        let (mean, occupied) = cell_means(&positions, &[1.0, 2.0, 4.0, 8.0], [3, 2, 4]);
        assert_eq!(mean.len(), 24);
        let cell = |x: usize, y: usize, z: usize| (z * 2 + y) * 3 + x;
        assert_eq!(mean[cell(2, 1, 3)], 4.5);
        assert_eq!(mean[cell(0, 0, 1)], 3.0);
        assert_eq!(occupied.iter().filter(|&&o| o).count(), 2);
    }
}
