//! The particle velocity field on the vertical mid-plane of the box (the paper's Fig. 2): the
//! particles whose centre lies in the middle cell layer `y ∈ [⌊n/2⌋, ⌊n/2⌋ + 1)`, mapped on the
//! cells of that layer as the mean per cell (reading S1, as for the correlation), giving the
//! in-plane components `(V_x, V_∥)` per occupied cell `(x, z)`.

/// Cell means of in-plane vectors on the mid-plane, index `z·n + x` (`None`: no particle).
#[derive(Clone, Debug, PartialEq)]
pub struct PlaneField {
    /// Cells per side.
    pub n: usize,
    /// `(V_x, V_∥)` per cell.
    pub cells: Vec<Option<[f64; 2]>>,
}

/// Maps `(v_x, v_par)` of the particles at `positions` (lattice units in `[0, n)`) on the
/// cells of the middle layer `y ∈ [⌊n/2⌋, ⌊n/2⌋ + 1)`.
pub fn mid_plane(positions: &[[f64; 3]], v_x: &[f64], v_par: &[f64], n: usize) -> PlaneField {
    let layer = n / 2;
    let mut sum = vec![[0.0; 2]; n * n];
    let mut count = vec![0u32; n * n];
    for (k, x) in positions.iter().enumerate() {
        let c = x.map(|c| (c.max(0.0) as usize).min(n - 1));
        if c[1] != layer {
            continue;
        }
        let i = c[2] * n + c[0];
        sum[i][0] += v_x[k];
        sum[i][1] += v_par[k];
        count[i] += 1;
    }
    let cells = sum
        .iter()
        .zip(&count)
        .map(|(s, &c)| (c > 0).then(|| s.map(|v| v / c as f64)))
        .collect();
    PlaneField { n, cells }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_middle_layer_is_mapped_as_cell_means() {
        let n = 4;
        let positions = [
            [0.5, 2.1, 3.2],
            [0.7, 2.9, 3.9],
            [1.5, 1.9, 0.0],
            [3.99, 2.0, 0.1],
        ];
        let f = mid_plane(&positions, &[1.0, 3.0, 9.0, -1.0], &[2.0, 4.0, 9.0, 0.5], n);
        assert_eq!(f.cells[3 * n], Some([2.0, 3.0]));
        assert_eq!(f.cells[3], Some([-1.0, 0.5]));
        assert_eq!(f.cells.iter().filter(|c| c.is_some()).count(), 2);
    }
}
