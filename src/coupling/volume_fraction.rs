//! The particle volume fraction on the grid and the mass source of Eq. (7).

use super::decomposition::Halo;
use super::grid_ops::{for_rows_mut, half_difference, steps};
use crate::fluid::fast::SimdLevel;
use crate::fluid::parallel::PARALLEL_MIN_NODES;
use crate::fluid::simd::simd_variants;
use crate::fluid::{Grid, ScalarField, VectorField};
use rayon::prelude::*;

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
/// `1 − (φ_old + φ_new)/2` (kept in `work`). Rows at instruction-set `level` (every level
/// gives the same bits; the tests compare them).
pub fn mass_source_at(
    grid: &Grid,
    halo: &Halo,
    inputs: &MassSourceInputs,
    level: SimdLevel,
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
    // step-average liquid fraction, with halo for the gradient (by planes on the pool)
    let plane = grid.plane_len();
    let average = |(w, (a, b)): (&mut [f64], (&[f64], &[f64]))| {
        for (w, (a, b)) in w.iter_mut().zip(a.iter().zip(b)) {
            *w = 1.0 - 0.5 * (a + b);
        }
    };
    let (old, new) = (&phi_old.data, &phi_new.data);
    if grid.len() >= PARALLEL_MIN_NODES {
        let inputs = old.par_chunks(plane).zip(new.par_chunks(plane));
        work.data
            .par_chunks_mut(plane)
            .zip(inputs)
            .for_each(average);
    } else {
        let inputs = old.chunks(plane).zip(new.chunks(plane));
        work.data.chunks_mut(plane).zip(inputs).for_each(average);
    }
    halo.fill_local(grid, 1, &mut [&mut work.data]);
    let work = &*work;
    let (nx, h) = (grid.n()[0], grid.halo());
    let [_, sy, sz] = steps(grid);
    let level = level.supported_or_baseline();
    // rows in parallel, each node written by its own row
    for_rows_mut(grid, [&mut out.data], |row, first| {
        // the row of `q` starting at allocated index `start`
        fn row_of(q: &[f64], start: usize, nx: usize) -> &[f64] {
            &q[start..start + nx]
        }
        let w = &work.data;
        let inputs = SourceRow {
            phi_new: row_of(&phi_new.data, first, nx),
            phi_old: row_of(&phi_old.data, first, nx),
            rho: row_of(&rho.data, first, nx),
            u: u.comp.each_ref().map(|c| row_of(c, first, nx)),
            work_x: &w[first - 1..first + nx + 1],
            work_y: (row_of(w, first + sy, nx), row_of(w, first - sy, nx)),
            work_z: (row_of(w, first + sz, nx), row_of(w, first - sz, nx)),
            dt,
        };
        let out = &mut row.slices[0][h..h + nx];
        // SAFETY: `level` is supported by this CPU (`supported_or_baseline`)
        unsafe { source_row_variants::run(level, &inputs, out) };
    });
}

/// One interior row's inputs of [`mass_source_at`], each slice the row's `nx` nodes (`work_x`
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
            half_difference(wx[x + 2], wx[x]),
            half_difference(yp[x], ym[x]),
            half_difference(zp[x], zm[x]),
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
    use crate::coupling::mapping::fill_halo;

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
        mass_source_at(
            &grid,
            &Halo::new(&grid, None),
            &inputs,
            SimdLevel::detect(),
            &mut work,
            &mut out,
        );
        for [x, y, z] in grid.interior() {
            assert_eq!(out.data[grid.interior_index(x, y, z)], 0.0);
        }
    }

    /// The rows of Eq. (7) give, at every instruction-set level this CPU has, the bits of the
    /// node formula with `gradient_at` (the per-node loop they replaced), on fields that vary
    /// along every axis, with a time derivative and an advective part.
    #[test]
    fn source_rows_equal_the_node_formula_at_every_level() {
        use crate::coupling::grid_ops::gradient_at;
        let grid = Grid::periodic_box([7, 5, 6]);
        let pairs = grid.periodic_halo_pairs();
        let halo = Halo::new(&grid, None);
        let wave = |x: [usize; 3], a: f64| {
            let [i, j, k] = x.map(|c| c as f64);
            (a * i + 1.3 * j - 0.7 * k).sin()
        };
        let mut phi_old = ScalarField::from_fn(&grid, |x| 0.02 + 0.01 * wave(x, 0.9));
        let mut phi_new = ScalarField::from_fn(&grid, |x| 0.021 + 0.012 * wave(x, 1.1));
        fill_halo(&mut phi_old.data, &pairs);
        fill_halo(&mut phi_new.data, &pairs);
        let rho = ScalarField::from_fn(&grid, |x| 1.0 + 1e-3 * wave(x, 0.4));
        let u = VectorField::from_fn(&grid, |x| {
            [
                1e-3 * wave(x, 0.3),
                -2e-3 * wave(x, 0.5),
                3e-4 * wave(x, 0.8),
            ]
        });
        let inputs = MassSourceInputs {
            phi_old: &phi_old,
            phi_new: &phi_new,
            rho: &rho,
            u: &u,
            dt: 0.75,
        };
        let mut work = ScalarField::filled(&grid, 0.0);
        let mut want = ScalarField::filled(&grid, 0.0);
        mass_source_at(
            &grid,
            &halo,
            &inputs,
            SimdLevel::Baseline,
            &mut work,
            &mut want,
        );
        for [x, y, z] in grid.interior() {
            let i = grid.interior_index(x, y, z);
            let dphi_l_dt = -(phi_new.data[i] - phi_old.data[i]) / inputs.dt;
            let grad = gradient_at(&grid, &work, i);
            let v = u.at(i);
            let advect = v[0] * grad[0] + v[1] * grad[1] + v[2] * grad[2];
            let node = -rho.data[i] / work.data[i] * (dphi_l_dt + advect);
            assert_eq!(want.data[i].to_bits(), node.to_bits(), "node {i}");
        }
        assert!(want.data.iter().any(|&s| s != 0.0));
        for level in [SimdLevel::Avx2, SimdLevel::Avx512] {
            let mut got = ScalarField::filled(&grid, 0.0);
            mass_source_at(&grid, &halo, &inputs, level, &mut work, &mut got);
            let bits = |f: &ScalarField| f.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want), "{level:?}");
        }
    }
}
