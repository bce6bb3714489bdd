//! The particle volume fraction on the grid and the mass source of Eq. (7).

use super::grid_ops::half_difference;
use crate::fluid::fast::SimdLevel;
use crate::fluid::simd::simd_variants;

// φ_p itself, `φ_p(x_j) = Σ_p w_j(x_p) V_p / V_l` with the weights of Eq. (18) and
// `V_l = h³ = 1` (Sec. II.B), is spread by both paths of the coupled step with
// `FastParticles::distribute_scalar` and folded by `Halo::fold` (one summation order on any
// decomposition). Eq. (7) is evaluated row by row in the step's sweep of the sources
// (`super::step_passes::source_sweep`).

/// The step-average liquid fraction `1 − (φ_old + φ_new)/2` of Eq. (7) at a node, from the
/// particle volume fraction at the start and the end of the step.
#[inline(always)]
pub(super) fn liquid_mean(phi_old: f64, phi_new: f64) -> f64 {
    1.0 - 0.5 * (phi_old + phi_new)
}

/// A scalar field around one interior row: the row with one node either side in x
/// (`nx + 2` values), and the rows at `y ± 1` and `z ± 1` (`nx` each).
pub(super) struct RowNeighbourhood<'a> {
    x: &'a [f64],
    y: (&'a [f64], &'a [f64]),
    z: (&'a [f64], &'a [f64]),
}

impl<'a> RowNeighbourhood<'a> {
    /// The neighbourhood in `q` (grid layout, halo filled) of the row of `nx` nodes that
    /// starts at allocated index `first`, with `sy`, `sz` the strides of y and z.
    pub(super) fn of(q: &'a [f64], first: usize, nx: usize, [sy, sz]: [usize; 2]) -> Self {
        let row = |start: usize| &q[start..start + nx];
        Self {
            x: &q[first - 1..first + nx + 1],
            y: (row(first + sy), row(first - sy)),
            z: (row(first + sz), row(first - sz)),
        }
    }
}

/// What Eq. (7) reads along one interior row (`nx` nodes): φ_p at the start and the end of
/// the step around the row (halo filled), and at the row's nodes the arriving density ρ⁻
/// and the velocity u* the particles saw.
pub(super) struct SourceRow<'a> {
    pub(super) phi_old: RowNeighbourhood<'a>,
    pub(super) phi_new: RowNeighbourhood<'a>,
    pub(super) rho_minus: &'a [f64],
    pub(super) u: [&'a [f64]; 3],
    pub(super) dt: f64,
}

/// Eq. (7), `f^φ = −(ρ_l/φ_l)[∂_t φ_l + u·∇φ_l]`, along one row, centred in time over the step
/// from φ_old to φ_new: `∂_t φ_l = −(φ_new − φ_old)/Δt`, and `φ_l`, `∇φ_l` (central
/// differences) of the step average [`liquid_mean`], formed at each node it is read at.
/// `ρ_l = ρ* = ρ⁻ + f^φ/2` is the density the particles saw (the lagged half source, scheme
/// note §8.9), with `s` holding the last step's `f^φ` on entry; `s` holds the new one on
/// return. Every slice is cut to the row's length where the loop sees it (no bounds checks:
/// the compiler vectorises the row; each node's operations and their order fixed, so every
/// instruction-set level gives the same bits).
#[inline(always)]
fn source_row(r: &SourceRow, s: &mut [f64]) {
    let nx = s.len();
    let (o, n) = (&r.phi_old, &r.phi_new);
    let (old_x, new_x) = (&o.x[..nx + 2], &n.x[..nx + 2]);
    let (oyp, oym, ozp, ozm) = (&o.y.0[..nx], &o.y.1[..nx], &o.z.0[..nx], &o.z.1[..nx]);
    let (nyp, nym, nzp, nzm) = (&n.y.0[..nx], &n.y.1[..nx], &n.z.0[..nx], &n.z.1[..nx]);
    let rho_minus = &r.rho_minus[..nx];
    let [u0, u1, u2] = r.u.map(|c| &c[..nx]);
    for x in 0..nx {
        // ρ* with the last step's f^φ, read before the node's new one is written
        let rho = rho_minus[x] + 0.5 * s[x];
        let dphi_l_dt = -(new_x[x + 1] - old_x[x + 1]) / r.dt;
        let grad = [
            half_difference(
                liquid_mean(old_x[x + 2], new_x[x + 2]),
                liquid_mean(old_x[x], new_x[x]),
            ),
            half_difference(liquid_mean(oyp[x], nyp[x]), liquid_mean(oym[x], nym[x])),
            half_difference(liquid_mean(ozp[x], nzp[x]), liquid_mean(ozm[x], nzm[x])),
        ];
        let advect = u0[x] * grad[0] + u1[x] * grad[1] + u2[x] * grad[2];
        s[x] = -rho / liquid_mean(old_x[x + 1], new_x[x + 1]) * (dphi_l_dt + advect);
    }
}

simd_variants! {
    /// [`source_row`] compiled for each instruction-set level (issue #16).
    source_row_variants ['a, 'b] (r: &'a SourceRow<'a>, s: &'b mut [f64]) {
        baseline: source_row(r, s),
        avx2: source_row(r, s),
        avx512: source_row(r, s),
    }
}

/// [`source_row`] at instruction-set `level`.
///
/// # Safety
/// `level` is supported by this CPU.
#[inline(always)]
pub(super) unsafe fn source_row_at(level: SimdLevel, r: &SourceRow, s: &mut [f64]) {
    // SAFETY: the caller's
    unsafe { source_row_variants::run(level, r, s) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coupling::mapping::fill_halo;
    use crate::fluid::{Grid, ScalarField, VectorField};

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

    /// Eq. (7) of the step's sweep on `phi_old → phi_new` with `ρ⁻ = rho`, `u* = u`, the last
    /// step's `f^φ = last`, at `level`: the new `f^φ`.
    fn sources(
        grid: &Grid,
        [phi_old, phi_new, rho, last]: [&ScalarField; 4],
        u: &VectorField,
        dt: f64,
        level: SimdLevel,
    ) -> ScalarField {
        use crate::coupling::step_passes::{source_sweep, SweepInputs};
        let inputs = SweepInputs {
            phi_old,
            phi_new,
            rho_minus: rho,
            j_minus: u,
            u,
            body: None,
            vf: true,
            dt,
        };
        let mut force = VectorField::filled(grid, [0.0; 3]);
        let mut out = last.clone();
        source_sweep(grid, &inputs, level, &mut force, &mut out);
        out
    }

    #[test]
    fn a_uniform_translation_of_a_uniform_fraction_has_no_source() {
        let grid = Grid::periodic_box([4, 4, 4]);
        let phi = ScalarField::filled(&grid, 0.02);
        let rho = ScalarField::filled(&grid, 1.0);
        let last = ScalarField::filled(&grid, 1e-3);
        let u = VectorField::filled(&grid, [1e-3, 0.0, 2e-3]);
        let out = sources(
            &grid,
            [&phi, &phi, &rho, &last],
            &u,
            1.0,
            SimdLevel::detect(),
        );
        for [x, y, z] in grid.interior() {
            assert_eq!(out.data[grid.interior_index(x, y, z)], 0.0);
        }
    }

    /// The rows of Eq. (7) give, at every instruction-set level this CPU has, the bits of the
    /// node formula with `gradient_at` on the field of the step-average liquid fraction and
    /// `ρ* = ρ⁻ + f^φ/2` with the last step's `f^φ` (the per-node loop and the fields of ρ* and
    /// of the average that the rows replaced), on fields that vary along every axis, with a
    /// time derivative and an advective part.
    #[test]
    fn source_rows_equal_the_node_formula_at_every_level() {
        use crate::coupling::grid_ops::gradient_at;
        let grid = Grid::periodic_box([7, 5, 6]);
        let pairs = grid.periodic_halo_pairs();
        let wave = |x: [usize; 3], a: f64| {
            let [i, j, k] = x.map(|c| c as f64);
            (a * i + 1.3 * j - 0.7 * k).sin()
        };
        let mut phi_old = ScalarField::from_fn(&grid, |x| 0.02 + 0.01 * wave(x, 0.9));
        let mut phi_new = ScalarField::from_fn(&grid, |x| 0.021 + 0.012 * wave(x, 1.1));
        fill_halo(&mut phi_old.data, &pairs);
        fill_halo(&mut phi_new.data, &pairs);
        let rho = ScalarField::from_fn(&grid, |x| 1.0 + 1e-3 * wave(x, 0.4));
        let last = ScalarField::from_fn(&grid, |x| 1e-4 * wave(x, 0.6));
        let u = VectorField::from_fn(&grid, |x| {
            [
                1e-3 * wave(x, 0.3),
                -2e-3 * wave(x, 0.5),
                3e-4 * wave(x, 0.8),
            ]
        });
        let dt = 0.75;
        let mut work = ScalarField::filled(&grid, 0.0);
        for (w, (a, b)) in work
            .data
            .iter_mut()
            .zip(phi_old.data.iter().zip(&phi_new.data))
        {
            *w = 1.0 - 0.5 * (a + b);
        }
        let fields = [&phi_old, &phi_new, &rho, &last];
        let want = sources(&grid, fields, &u, dt, SimdLevel::Baseline);
        for [x, y, z] in grid.interior() {
            let i = grid.interior_index(x, y, z);
            let rho_star = rho.data[i] + 0.5 * last.data[i];
            let dphi_l_dt = -(phi_new.data[i] - phi_old.data[i]) / dt;
            let grad = gradient_at(&grid, &work, i);
            let v = u.at(i);
            let advect = v[0] * grad[0] + v[1] * grad[1] + v[2] * grad[2];
            let node = -rho_star / work.data[i] * (dphi_l_dt + advect);
            assert_eq!(want.data[i].to_bits(), node.to_bits(), "node {i}");
        }
        assert!(want.data.iter().any(|&s| s != 0.0));
        for level in [SimdLevel::Avx2, SimdLevel::Avx512] {
            let got = sources(&grid, fields, &u, dt, level);
            let bits = |f: &ScalarField| f.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want), "{level:?}");
        }
    }
}
