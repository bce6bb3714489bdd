//! The particle velocity field on the vertical mid-plane of the box (the paper's Fig. 2): the
//! particles whose centre lies in the middle cell layer `y ∈ [⌊n/2⌋, ⌊n/2⌋ + 1)`, mapped on the
//! cells of that layer as the mean per cell (reading S1, as for the correlation), giving the
//! in-plane components `(V_x, V_∥)` per occupied cell `(x, z)`.

use super::correlation::cell_means;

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
    let (mx, occupied) = cell_means(positions, v_x, [n; 3]);
    let (mp, _) = cell_means(positions, v_par, [n; 3]);
    let cells = (0..n * n)
        .map(|i| {
            let (z, x) = (i / n, i % n);
            let c = (z * n + layer) * n + x;
            occupied[c].then(|| [mx[c], mp[c]])
        })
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
