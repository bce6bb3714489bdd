//! The particle volume fraction on the grid and the mass source of Eq. (7).

use super::grid_ops::for_rows_mut;
use super::mapping::fill_halo;
use crate::fluid::fast::SimdLevel;
use crate::fluid::simd::simd_variants;
use crate::fluid::{Grid, ScalarField, VectorField};

// φ_p itself, `φ_p(x_j) = Σ_p w_j(x_p) V_p / V_l` with the weights of Eq. (18) and
// `V_l = h³ = 1` (Sec. II.B), is spread by both paths of the coupled step with
// `FastParticles::distribute_scalar` and folded by `Halo::fold` (one summation order on any
// decomposition).

/// What Eq. (7) is evaluated from over one step.
pub struct MassSourceInputs<'a> {
    /// Particle volume fraction at the start of the step (halo filled).
    pub phi_old: &'a ScalarField,
    /// Particle volume fraction at the end of the step (halo filled).
    pub phi_new: &'a ScalarField,
    /// Node density the particles saw.
    pub rho: &'a ScalarField,
    /// Node velocity the particles saw.
    pub u: &'a VectorField,
    /// Time step.
    pub dt: f64,
}

/// Eq. (7), `f^φ = −(ρ_l/φ_l)[∂_t φ_l + u·∇φ_l]`, over the step from `phi_old` to `phi_new`,
/// centred in time: `∂_t φ_l = −(φ_new − φ_old)/Δt`, and `φ_l`, `∇φ_l` from the step average
/// `1 − (φ_old + φ_new)/2` (kept in `work`).
pub fn mass_source(
    grid: &Grid,
    pairs: &[(usize, usize)],
    inputs: &MassSourceInputs,
    work: &mut ScalarField,
    out: &mut ScalarField,
) {
    let MassSourceInputs {
        phi_old,
        phi_new,
        rho,
        u,
        dt,
    } = *inputs;
    // step-average liquid fraction, with halo for the gradient
    for (w, (a, b)) in work
        .data
        .iter_mut()
        .zip(phi_old.data.iter().zip(&phi_new.data))
    {
        *w = 1.0 - 0.5 * (a + b);
    }
    fill_halo(&mut work.data, pairs);
    let work = &*work;
    let (nx, h) = (grid.n()[0], grid.halo());
    let [_, sy, sz] = [1, grid.alloc()[0], grid.plane_len()];
    let level = SimdLevel::detect();
    // rows in parallel, each node written by its own row
    for_rows_mut(grid, [&mut out.data], |row, first| {
        fn run(q: &[f64], start: isize, nx: usize) -> &[f64] {
            &q[start as usize..start as usize + nx]
        }
        let at = first as isize;
        let (sy, sz) = (sy as isize, sz as isize);
        let inputs = SourceRow {
            phi_new: run(&phi_new.data, at, nx),
            phi_old: run(&phi_old.data, at, nx),
            rho: run(&rho.data, at, nx),
            u: u.comp.each_ref().map(|c| run(c, at, nx)),
            work_x: &work.data[first - 1..first + nx + 1],
            work_y: (run(&work.data, at + sy, nx), run(&work.data, at - sy, nx)),
            work_z: (run(&work.data, at + sz, nx), run(&work.data, at - sz, nx)),
            dt,
        };
        let out = &mut row.slices[0][h..h + nx];
        // SAFETY: the detected level is this CPU's
        unsafe { source_row_variants::run(level, &inputs, out) };
    });
}

/// One interior row's inputs of [`mass_source`], each slice the row's `nx` nodes (`work_x`
/// with one more either side, `work_y`, `work_z` the rows at `±1`).
struct SourceRow<'a> {
    phi_new: &'a [f64],
    phi_old: &'a [f64],
    rho: &'a [f64],
    u: [&'a [f64]; 3],
    work_x: &'a [f64],
    work_y: (&'a [f64], &'a [f64]),
    work_z: (&'a [f64], &'a [f64]),
    dt: f64,
}

/// Eq. (7) along one row: the arithmetic of `gradient_at` and the node formula, with every
/// slice cut to the row's length where the loop sees it (no bounds checks: the compiler
/// vectorises the row; each node's operations and their order unchanged, so the same bits).
#[inline(always)]
fn source_row(r: &SourceRow, out: &mut [f64]) {
    let nx = out.len();
    let (pn, po, rho) = (&r.phi_new[..nx], &r.phi_old[..nx], &r.rho[..nx]);
    let [u0, u1, u2] = r.u.map(|c| &c[..nx]);
    let wx = &r.work_x[..nx + 2];
    let (yp, ym) = (&r.work_y.0[..nx], &r.work_y.1[..nx]);
    let (zp, zm) = (&r.work_z.0[..nx], &r.work_z.1[..nx]);
    for x in 0..nx {
        let dphi_l_dt = -(pn[x] - po[x]) / r.dt;
        // `gradient_at`: central differences along x, y, z
        let grad = [
            0.5 * (wx[x + 2] - wx[x]),
            0.5 * (yp[x] - ym[x]),
            0.5 * (zp[x] - zm[x]),
        ];
        let advect = u0[x] * grad[0] + u1[x] * grad[1] + u2[x] * grad[2];
        out[x] = -rho[x] / wx[x + 1] * (dphi_l_dt + advect);
    }
}

simd_variants! {
    /// [`source_row`] compiled for each instruction-set level (issue #16).
    source_row_variants ['a, 'b] (r: &'a SourceRow<'a>, out: &'b mut [f64]) {
        baseline: source_row(r, out),
        avx2: source_row(r, out),
        avx512: source_row(r, out),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// φ_p as the coupled step spreads it (slabs, then the fold) holds exactly the volume
    /// spread, with particles against the periodic seam in z.
    #[test]
    fn deposited_volume_is_conserved() {
        use crate::coupling::decomposition::Halo;
        use crate::coupling::fast_particles::FastParticles;
        use crate::particles::Particles;
        let grid = Grid::periodic_box([6, 6, 6]);
        let pos: Vec<[f64; 3]> = (0..50)
            .map(|p| {
                let t = p as f64;
                [(t * 1.37) % 6.0, (t * 2.71) % 6.0, 5.999_999_999]
            })
            .collect();
        let particles = Particles::at_rest(&pos, [6.0; 3]);
        let mut phi = ScalarField::filled(&grid, 0.0);
        let mut fast = FastParticles::default();
        fast.bucket(&grid, &particles);
        fast.distribute_scalar(&grid, &particles, |_| 0.01, &mut phi.data);
        let halo = Halo::new(&grid, None);
        halo.fold(&grid, &mut [&mut phi.data]);
        halo.fill(&grid, &mut [&mut phi.data]);
        let total: f64 = grid
            .interior()
            .map(|[x, y, z]| phi.data[grid.interior_index(x, y, z)])
            .sum();
        assert!((total - 0.5).abs() < 1e-14);
    }

    #[test]
    fn a_uniform_translation_of_a_uniform_fraction_has_no_source() {
        let grid = Grid::periodic_box([4, 4, 4]);
        let pairs = grid.periodic_halo_pairs();
        let phi = ScalarField::filled(&grid, 0.02);
        let rho = ScalarField::filled(&grid, 1.0);
        let u = VectorField::filled(&grid, [1e-3, 0.0, 2e-3]);
        let mut work = ScalarField::filled(&grid, 0.0);
        let mut out = ScalarField::filled(&grid, 1.0);
        let inputs = MassSourceInputs {
            phi_old: &phi,
            phi_new: &phi,
            rho: &rho,
            u: &u,
            dt: 1.0,
        };
        mass_source(&grid, &pairs, &inputs, &mut work, &mut out);
        for [x, y, z] in grid.interior() {
            assert_eq!(out.data[grid.interior_index(x, y, z)], 0.0);
        }
    }
}
