//! The coupled step's own passes over the grid (module [`super::system`], steps 1 and 4–6):
//! the node velocity `u*` with the lagged half force, and one sweep of the sources (the
//! back-coupling force density with its sums, the mass source of Eq. 7, and the sums of the
//! total-momentum compensation and of the mass source's momentum), which reads each array
//! once where three passes and an averaging pass had read them again (issue #16).
//!
//! Each is built of row functions compiled per instruction-set level (`simd_variants!`, issue #16):
//! a row's slices are cut to its length once, so its loops run without bounds checks, and u*,
//! which sums nothing, goes four nodes to a vector. No product and sum is fused and every sum
//! keeps the order of the per-node formula it replaces (node by node in x, rows in y, one
//! running sum per z-plane where [`crate::fluid::diagnostics::plane_sums`] had one), so every
//! level gives the bits of those formulas (the tests below compare them at every level this
//! CPU has). Timed alone on the base case's 50³ grid (1 thread), u* took 1.2–1.5 ms against
//! 1.5–2.1 for the per-node loop, the force density ~0.95 against ~1.0; the sums, bound by
//! their reads of eight arrays, took the same time either way (their quotients vectorised in
//! blocks, then added lane by lane, ran slower and are not kept). Nor did summing each row in
//! eight interleaved chains, which made the quotients and the sums 8-wide vectors, nor asking
//! for the sweep's 17 streams ahead as in the fluid kernel: neither made the sources phase
//! faster (23rd session, alternated builds: the chains 1.18× and, in a second form, 1.03×,
//! against 0.96–0.99× and 1.05–1.08× for the unchanged phases in the same alternations; see
//! the README's performance section).

use super::grid_ops::{for_rows_mut, steps};
use super::volume_fraction::{source_row_at, RowNeighbourhood, SourceRow};
use crate::fluid::fast::SimdLevel;
use crate::fluid::fields::{split_rows, RowSlices};
use crate::fluid::parallel::PARALLEL_MIN_NODES;
use crate::fluid::simd::simd_variants;
use crate::fluid::{Grid, ScalarField, VectorField};
use rayon::prelude::*;

/// The `nx` values of a row that starts at allocated index `first`.
#[inline(always)]
fn row_of(c: &[f64], first: usize, nx: usize) -> &[f64] {
    &c[first..first + nx]
}

/// The three components' rows of `v` that start at `first`.
#[inline(always)]
fn vector_row(v: &VectorField, first: usize, nx: usize) -> [&[f64]; 3] {
    v.comp.each_ref().map(|c| row_of(c, first, nx))
}

/// What [`lagged_velocity`] reads: the arriving moments and the last step's force.
pub struct LaggedInputs<'a> {
    /// The arriving density ρ⁻.
    pub rho_minus: &'a ScalarField,
    /// The arriving momentum j⁻.
    pub j_minus: &'a VectorField,
    /// The last step's force density f^{n−1}.
    pub force: &'a VectorField,
    /// The last step's uniform compensating force F_c.
    pub uniform: [f64; 3],
}

/// One row of [`LaggedInputs`] (its `nx` values each).
struct LaggedRow<'a> {
    rho: &'a [f64],
    j: [&'a [f64]; 3],
    f: [&'a [f64]; 3],
    uniform: [f64; 3],
}

/// `u* = (j⁻ + (f + F_c)/2)/ρ⁻` (scheme note §8.9, the lagged half force) on one row, into
/// `out = [u*_x, u*_y, u*_z]` (the row's `nx` nodes each). Its density `ρ* = ρ⁻ + f^φ/2` is
/// formed where it is read, in the mass source's rows ([`source_sweep`]).
#[inline(always)]
fn lagged_row(r: &LaggedRow, out: [&mut [f64]; 3]) {
    let nx = out[0].len();
    let rho = &r.rho[..nx];
    for (a, u) in out.into_iter().enumerate() {
        let (j, f, u) = (&r.j[a][..nx], &r.f[a][..nx], &mut u[..nx]);
        let c = r.uniform[a];
        for x in 0..nx {
            u[x] = (j[x] + 0.5 * (f[x] + c)) / rho[x];
        }
    }
}

simd_variants! {
    /// [`lagged_row`] compiled for each instruction-set level (the same bits at every level).
    lagged_row_variants ['a, 'b] (row: &'a LaggedRow<'a>, out: [&'b mut [f64]; 3]) {
        baseline: lagged_row(row, out),
        avx2: lagged_row(row, out),
        avx512: lagged_row(row, out),
    }
}

/// Step 1: `u*` at every interior node from the arriving moments and the last step's force
/// (`lagged_row`), rows at instruction-set `level` (every level gives the same bits; one this
/// CPU lacks falls back to the baseline). The halo is not written.
pub fn lagged_velocity(
    grid: &Grid,
    inp: &LaggedInputs,
    level: SimdLevel,
    u_star: &mut VectorField,
) {
    let (nx, h) = (grid.n()[0], grid.halo());
    let level = level.supported_or_baseline();
    let [ux, uy, uz] = u_star.comp.each_mut().map(|c| c.as_mut_slice());
    for_rows_mut(grid, [ux, uy, uz], |row, first| {
        let r = LaggedRow {
            rho: row_of(&inp.rho_minus.data, first, nx),
            j: vector_row(inp.j_minus, first, nx),
            f: vector_row(inp.force, first, nx),
            uniform: inp.uniform,
        };
        let out = row.slices.each_mut().map(|s| &mut s[h..h + nx]);
        // SAFETY: `level` is supported by this CPU (`supported_or_baseline`)
        unsafe { lagged_row_variants::run(level, &r, out) };
    });
}

/// The force density on one row (its `nx` nodes): the spread force `F` in `f` becomes
/// `F/φ_l` with `φ_l = 1 − φ_p` where `vf` (Eq. 10; reading P11: `φ_l = 1` without the
/// volume-fraction terms), in place. Returns `[Σ F (3), Σ f (3), flag]` over the row in x
/// order; `flag = 1` if some node has no liquid (`φ_l` NaN or ≤ 0), which is then left as it
/// is and out of the sums (the step fails on the flag).
#[inline(always)]
fn force_density_row(phi_p: &[f64], vf: bool, f: [&mut [f64]; 3]) -> [f64; 7] {
    let nx = f[0].len();
    let phi_p = &phi_p[..nx];
    let mut acc = [0.0f64; 7];
    let [fx, fy, fz] = f.map(|c| &mut c[..nx]);
    for x in 0..nx {
        let phi_l = 1.0 - phi_p[x];
        if phi_l.is_nan() || phi_l <= 0.0 {
            acc[6] = 1.0; // flag: this node has no liquid
            continue;
        }
        // six independent chains of sums (sums in blocks of vectorised quotients counted
        // fewer instructions but ran slower)
        for (a, row) in [&mut *fx, &mut *fy, &mut *fz].into_iter().enumerate() {
            let raw = row[x];
            acc[a] += raw;
            let v = if vf { raw / phi_l } else { raw };
            row[x] = v;
            acc[3 + a] += v;
        }
    }
    acc
}

simd_variants! {
    /// [`force_density_row`] compiled for each instruction-set level (the same bits at every
    /// level).
    force_density_variants ['a, 'b] (phi_p: &'a [f64], vf: bool, f: [&'b mut [f64]; 3]) -> [f64; 7] {
        baseline: force_density_row(phi_p, vf, f),
        avx2: force_density_row(phi_p, vf, f),
        avx512: force_density_row(phi_p, vf, f),
    }
}

/// One row of what the compensation sums of [`source_sweep`] read (its `nx` values each).
struct CompensationRow<'a> {
    s: &'a [f64],
    rho: &'a [f64],
    j: [&'a [f64]; 3],
    f: [&'a [f64]; 3],
}

/// Adds, node by node in x, `[(j⁻ + f/2)·f^φ/ρ⁻ (3), f^φ/(2ρ⁻), f^φ]` of one row to `acc`.
#[inline(always)]
fn compensation_row(r: &CompensationRow, acc: &mut [f64; 5]) {
    let nx = r.s.len();
    let (rho, j, f) = (&r.rho[..nx], r.j.map(|c| &c[..nx]), r.f.map(|c| &c[..nx]));
    for (x, &s) in r.s.iter().enumerate() {
        for c in 0..3 {
            acc[c] += (j[c][x] + 0.5 * f[c][x]) * s / rho[x];
        }
        acc[3] += 0.5 * s / rho[x];
        acc[4] += s;
    }
}

simd_variants! {
    /// [`compensation_row`] compiled for each instruction-set level (the same bits at every
    /// level).
    compensation_row_variants ['a, 'b] (row: &'a CompensationRow<'a>, acc: &'b mut [f64; 5]) {
        baseline: compensation_row(row, acc),
        avx2: compensation_row(row, acc),
        avx512: compensation_row(row, acc),
    }
}

/// What [`source_sweep`] reads besides the force and the mass source it overwrites.
pub struct SweepInputs<'a> {
    /// Particle volume fraction at the start of the step, halo filled (`φ_l = 1 − φ_p` of
    /// the force density, and φ_old of Eq. 7).
    pub phi_old: &'a ScalarField,
    /// Particle volume fraction at the end of the step, halo filled.
    pub phi_new: &'a ScalarField,
    /// The step's arriving density ρ⁻.
    pub rho_minus: &'a ScalarField,
    /// The step's arriving momentum j⁻.
    pub j_minus: &'a VectorField,
    /// The node velocity u* the particles saw.
    pub u: &'a VectorField,
    /// An external body force, added to the force density after its sums (verification
    /// only: `CoupledSystem::body_force`).
    pub body: Option<&'a VectorField>,
    /// The volume-fraction terms (two-way coupling with them on): `f = F/φ_l`, the mass
    /// source of Eq. (7) and its compensation sums; without them `f = F` and `f^φ = 0`.
    pub vf: bool,
    /// Time step.
    pub dt: f64,
}

/// The sums [`source_sweep`] gives per interior z-plane.
pub const SWEEP_SUMS: usize = 12;

/// Steps 4–6 in one sweep over the interior rows, each row at instruction-set `level` (every
/// level gives the same bits):
/// - step 4, the force density `f = F/φ_l` (Eq. 10) from the spread force `F` in `force`, in
///   place (`force_density_row`), then the body force if any;
/// - step 5, the mass source of Eq. (7) (`volume_fraction::source_row_at`): `mass_source`
///   holds the last step's `f^φ` on entry (for `ρ* = ρ⁻ + f^φ/2`) and this step's on return;
/// - step 6, the compensation sums (`compensation_row`) of the new `f^φ` and `f` (the body
///   force included: it is in the collision's node velocity).
///
/// Returns per interior z-plane `[Σ F (3), Σ f (3), flag, A (3), B, Σ f^φ]`: the force
/// density's sums of `force_density_row` (rows added in row order; `flag` = 1 where some
/// node has no liquid), and `Σ [(j⁻ + f/2)·f^φ/ρ⁻, f^φ/(2ρ⁻), f^φ]` (one running sum per
/// plane, node by node), the `A` and `B` of `Σ u f^φ = A + B F_c` with the node velocity of
/// the collision `u = (j⁻ + (f + F_c)/2)/ρ⁻` (scheme note §4 step 2) and the mass added.
/// The total-momentum compensation solves for `F_c` with them
/// (`Compensation::TotalMomentum`), and the step's budget takes `Σ u f^φ` from them, so that
/// no pass over the collision's node values is needed. Planes in parallel on grids large
/// enough, the rows of a plane in y order.
pub fn source_sweep(
    grid: &Grid,
    inp: &SweepInputs,
    level: SimdLevel,
    force: &mut VectorField,
    mass_source: &mut ScalarField,
) -> Vec<[f64; SWEEP_SUMS]> {
    let (nx, h) = (grid.n()[0], grid.halo());
    let [_, ny, nz] = grid.n();
    let [_, sy, sz] = steps(grid);
    let level = level.supported_or_baseline();
    let [fx, fy, fz] = force.comp.each_mut().map(|c| c.as_mut_slice());
    let mut rows = split_rows([fx, fy, fz, &mut mass_source.data], grid).into_iter();
    let planes: Vec<Vec<RowSlices<4>>> =
        (0..nz).map(|_| rows.by_ref().take(ny).collect()).collect();
    let plane = |rows: Vec<RowSlices<4>>| {
        let (mut density, mut compensation) = ([0.0; 7], [0.0; 5]);
        for mut row in rows {
            let first = grid.interior_index(0, row.yz[0], row.yz[1]);
            let [fx, fy, fz, s] = row.slices.each_mut().map(|c| &mut c[h..h + nx]);
            let phi = row_of(&inp.phi_old.data, first, nx);
            let f = [&mut *fx, &mut *fy, &mut *fz];
            // SAFETY: `level` is supported by this CPU (`supported_or_baseline`)
            let sums = unsafe { force_density_variants::run(level, phi, inp.vf, f) };
            for (total, s) in density.iter_mut().zip(sums) {
                *total += s;
            }
            if let Some(body) = inp.body {
                let f = [&mut *fx, &mut *fy, &mut *fz];
                for (f, b) in f.into_iter().zip(vector_row(body, first, nx)) {
                    for (fi, bi) in f.iter_mut().zip(b) {
                        *fi += bi;
                    }
                }
            }
            if !inp.vf {
                s.fill(0.0);
                continue;
            }
            let r = SourceRow {
                phi_old: RowNeighbourhood::of(&inp.phi_old.data, first, nx, [sy, sz]),
                phi_new: RowNeighbourhood::of(&inp.phi_new.data, first, nx, [sy, sz]),
                rho_minus: row_of(&inp.rho_minus.data, first, nx),
                u: vector_row(inp.u, first, nx),
                dt: inp.dt,
            };
            // SAFETY: as above
            unsafe { source_row_at(level, &r, s) };
            let c = CompensationRow {
                s: &*s,
                rho: r.rho_minus,
                j: vector_row(inp.j_minus, first, nx),
                f: [&*fx, &*fy, &*fz],
            };
            // SAFETY: as above
            unsafe { compensation_row_variants::run(level, &c, &mut compensation) };
        }
        let mut out = [0.0; SWEEP_SUMS];
        out[..7].copy_from_slice(&density);
        out[7..].copy_from_slice(&compensation);
        out
    };
    if grid.len() >= PARALLEL_MIN_NODES {
        planes.into_par_iter().map(plane).collect()
    } else {
        planes.into_iter().map(plane).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::diagnostics::{plane_sums, source_plane_sums};
    use crate::fluid::Forcing;

    /// What the tests step from: a grid whose rows are longer than one block and not a
    /// multiple of it, every field filled with distinct values at every allocated node, halo
    /// included (ρ⁻ near 1, φ_p small, the rest of either sign).
    struct Fields {
        grid: Grid,
        rho: ScalarField,
        source: ScalarField,
        phi: ScalarField,
        phi_new: ScalarField,
        j: VectorField,
        f: VectorField,
        u: VectorField,
    }

    fn fields() -> Fields {
        let grid = Grid::periodic_box([37, 5, 6]);
        let value = |seed: u64, i: usize| {
            let h = (i as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ seed;
            (h % 100_003) as f64 / 100_003.0 - 0.5
        };
        let scalar = |seed: u64, scale: f64, offset: f64| {
            let mut s = ScalarField::filled(&grid, 0.0);
            for (i, v) in s.data.iter_mut().enumerate() {
                *v = offset + scale * value(seed, i);
            }
            s
        };
        let vector = |seed: u64| {
            let mut v = VectorField::filled(&grid, [0.0; 3]);
            for (a, c) in v.comp.iter_mut().enumerate() {
                for (i, x) in c.iter_mut().enumerate() {
                    *x = 1e-3 * value(seed + a as u64, i);
                }
            }
            v
        };
        Fields {
            rho: scalar(1, 0.02, 1.0),
            source: scalar(2, 1e-4, 0.0),
            phi: scalar(3, 0.1, 0.06),
            phi_new: scalar(4, 0.1, 0.06),
            j: vector(10),
            f: vector(20),
            u: vector(30),
            grid,
        }
    }

    /// [`source_sweep`] on `x` at `level`: the force density, the mass source and the sums.
    fn sweep(
        x: &Fields,
        vf: bool,
        body: Option<&VectorField>,
        level: SimdLevel,
    ) -> (VectorField, ScalarField, Vec<[f64; SWEEP_SUMS]>) {
        let inputs = SweepInputs {
            phi_old: &x.phi,
            phi_new: &x.phi_new,
            rho_minus: &x.rho,
            j_minus: &x.j,
            u: &x.u,
            body,
            vf,
            dt: 0.75,
        };
        let (mut f, mut s) = (x.f.clone(), x.source.clone());
        let sums = source_sweep(&x.grid, &inputs, level, &mut f, &mut s);
        (f, s, sums)
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    fn levels() -> [SimdLevel; 3] {
        [SimdLevel::Baseline, SimdLevel::Avx2, SimdLevel::Avx512]
    }

    /// The rows of step 1 give, at every level, the bits of the per-node formula.
    #[test]
    fn lagged_velocity_equals_the_node_formula_at_every_level() {
        let Fields {
            grid, rho, j, f, ..
        } = fields();
        let uniform = [1e-5, -2e-5, 3e-6];
        let (nx, h) = (grid.n()[0], grid.halo());
        let mut want_u = VectorField::filled(&grid, [0.0; 3]);
        let [ux, uy, uz] = want_u.comp.each_mut().map(|c| c.as_mut_slice());
        for_rows_mut(&grid, [ux, uy, uz], |row, first| {
            for x in 0..nx {
                let i = first + x;
                for a in 0..3 {
                    row.slices[a][h + x] =
                        (j.comp[a][i] + 0.5 * (f.comp[a][i] + uniform[a])) / rho.data[i];
                }
            }
        });
        let inp = LaggedInputs {
            rho_minus: &rho,
            j_minus: &j,
            force: &f,
            uniform,
        };
        for level in levels() {
            let mut got_u = VectorField::filled(&grid, [0.0; 3]);
            lagged_velocity(&grid, &inp, level, &mut got_u);
            for a in 0..3 {
                assert_eq!(bits(&got_u.comp[a]), bits(&want_u.comp[a]), "{level:?}");
            }
        }
    }

    /// The per-node force density and its sums (the step's former loop), for comparison:
    /// serial, node by node in x, each row's sums added to its plane's in y order.
    fn force_density_by_node(
        grid: &Grid,
        phi_p: &ScalarField,
        vf: bool,
        force: &mut VectorField,
    ) -> Vec<[f64; 7]> {
        let [nx, ny, nz] = grid.n();
        (0..nz)
            .map(|z| {
                let mut plane = [0.0f64; 7];
                for y in 0..ny {
                    let mut acc = [0.0f64; 7];
                    for x in 0..nx {
                        let i = grid.interior_index(x, y, z);
                        let phi_l = 1.0 - phi_p.data[i];
                        if phi_l.is_nan() || phi_l <= 0.0 {
                            acc[6] = 1.0;
                            continue;
                        }
                        for a in 0..3 {
                            let raw = force.comp[a][i];
                            acc[a] += raw;
                            let f = if vf { raw / phi_l } else { raw };
                            force.comp[a][i] = f;
                            acc[3 + a] += f;
                        }
                    }
                    for (p, r) in plane.iter_mut().zip(acc) {
                        *p += r;
                    }
                }
                plane
            })
            .collect()
    }

    /// The sweep's force density and its sums give, at every level, with and without the
    /// volume-fraction terms and with nodes that have no liquid (φ_p = 1, NaN), the bits of
    /// the per-node loop; a body force is added at the interior nodes after the sums; without
    /// the volume-fraction terms the mass source and its sums are zero.
    #[test]
    fn force_density_equals_the_node_formula_at_every_level() {
        let mut x = fields();
        let grid = x.grid.clone();
        let body = VectorField::from_fn(&grid, |[i, j, k]| {
            [1e-4 * i as f64, -2e-4 * j as f64, 3e-4 * k as f64 + 1e-5]
        });
        for (dry, vf) in [(false, true), (false, false), (true, true), (true, false)] {
            if dry {
                x.phi.data[grid.interior_index(3, 1, 2)] = 1.0;
                x.phi.data[grid.interior_index(30, 4, 5)] = f64::NAN;
            }
            let mut want = x.f.clone();
            let want_sums = force_density_by_node(&grid, &x.phi, vf, &mut want);
            assert_eq!(want_sums.iter().any(|s| s[6] != 0.0), dry);
            for level in levels() {
                let (got, source, sums) = sweep(&x, vf, None, level);
                let density: Vec<[f64; 7]> =
                    sums.iter().map(|s| std::array::from_fn(|k| s[k])).collect();
                let flat = |s: &[[f64; 7]]| bits(&s.concat());
                assert_eq!(flat(&density), flat(&want_sums), "{level:?} {vf} {dry}");
                for a in 0..3 {
                    assert_eq!(bits(&got.comp[a]), bits(&want.comp[a]), "{level:?}");
                }
                if !vf {
                    assert!(grid
                        .interior()
                        .all(|[i, j, k]| { source.data[grid.interior_index(i, j, k)] == 0.0 }));
                    assert!(sums.iter().all(|s| s[7..].iter().all(|&v| v == 0.0)));
                }
                // (the compensation sums take the body force: it is in the collision's u)
                let (with_body, _, body_sums) = sweep(&x, vf, Some(&body), level);
                let with: Vec<[f64; 7]> = body_sums
                    .iter()
                    .map(|s| std::array::from_fn(|k| s[k]))
                    .collect();
                assert_eq!(flat(&with), flat(&density), "{level:?}");
                for [i, j, k] in grid.interior() {
                    let n = grid.interior_index(i, j, k);
                    for a in 0..3 {
                        let want = got.comp[a][n] + body.comp[a][n];
                        assert_eq!(with_body.comp[a][n].to_bits(), want.to_bits());
                    }
                }
            }
        }
    }

    /// The sweep's compensation sums give, at every level, the bits of the per-node sums
    /// over [`plane_sums`] of the new mass source and the new force density.
    #[test]
    fn compensation_sums_equal_the_node_formula_at_every_level() {
        let x = fields();
        for level in levels() {
            let (f, source, sums) = sweep(&x, true, None, level);
            let (j, rho) = (&x.j, &x.rho);
            let want = plane_sums(&x.grid, |i| {
                let (s, r) = (source.data[i], rho.data[i]);
                let a: [f64; 3] =
                    std::array::from_fn(|c| (j.comp[c][i] + 0.5 * f.comp[c][i]) * s / r);
                [a[0], a[1], a[2], 0.5 * s / r, s]
            });
            let got: Vec<[f64; 5]> = sums
                .iter()
                .map(|s| std::array::from_fn(|k| s[7 + k]))
                .collect();
            assert_eq!(bits(&got.concat()), bits(&want.concat()), "{level:?}");
            assert!(want.iter().all(|p| p[4] != 0.0));
        }
    }

    /// `A + B F_c` from the sums is the mass source's momentum `Σ u f^φ` of
    /// [`source_plane_sums`] with the collision's node velocity `u = (j⁻ + (f + F_c)/2)/ρ⁻`,
    /// up to the round-off of the two summation orders, and the last sum is `Σ f^φ`.
    #[test]
    fn compensation_sums_give_the_source_momentum_at_every_level() {
        let x = fields();
        let grid = &x.grid;
        let uniform = [1e-5, -2e-5, 3e-6];
        for level in levels() {
            let (f, source, planes) = sweep(&x, true, None, level);
            let mut u = VectorField::filled(grid, [0.0; 3]);
            for i in 0..grid.len() {
                for c in 0..3 {
                    u.comp[c][i] =
                        (x.j.comp[c][i] + 0.5 * (f.comp[c][i] + uniform[c])) / x.rho.data[i];
                }
            }
            let forcing = Forcing {
                force: None,
                uniform_force: [0.0; 3],
                mass_source: Some(&source),
            };
            let want: [f64; 4] = source_plane_sums(grid, &u, &forcing)
                .iter()
                .fold([0.0; 4], |t, p| std::array::from_fn(|k| t[k] + p[k]));
            let scale: f64 = grid
                .interior()
                .map(|[i, j, k]| source.data[grid.interior_index(i, j, k)].abs())
                .sum();
            let t: [f64; 5] = planes
                .iter()
                .fold([0.0; 5], |t, p| std::array::from_fn(|k| t[k] + p[7 + k]));
            assert!((t[4] - want[0]).abs() <= 1e-14 * scale, "{level:?}");
            for c in 0..3 {
                let got = t[c] + t[3] * uniform[c];
                // |u| ≲ 2e-3 here: the sums are of terms up to 2e-3 |f^φ|
                assert!(
                    (got - want[1 + c]).abs() <= 1e-15 * scale,
                    "{level:?} {c}: {got} {}",
                    want[1 + c]
                );
            }
        }
    }
}
