//! The coupled step's own passes over the grid (module [`super::system`], steps 1, 4 and 6):
//! the node velocity `u*` with the lagged half force, the back-coupling force density with
//! its sums, and the sums of the total-momentum compensation and of the mass source's
//! momentum.
//!
//! Each is a row function compiled per instruction-set level (`simd_variants!`, issue #16):
//! a row's slices are cut to its length once, so its loops run without bounds checks, and u*,
//! which sums nothing, goes four nodes to a vector. No product and sum is fused and every sum
//! keeps the order of the per-node formula it replaces (node by node in x, rows in y, one
//! running sum per z-plane where [`crate::fluid::diagnostics::plane_sums`] had one), so every
//! level gives the bits of those formulas (the tests below compare them at every level this
//! CPU has). Timed alone on the base case's 50³ grid (1 thread), u* took 1.2–1.5 ms against
//! 1.5–2.1 for the per-node loop, the force density ~0.95 against ~1.0; the sums, bound by
//! their reads of eight arrays, took the same time either way (their quotients vectorised in
//! blocks, then added lane by lane, ran slower and are not kept).

use super::grid_ops::{for_rows_mut, plane_sums_rows_mut};
use crate::fluid::fast::SimdLevel;
use crate::fluid::parallel::{map_collect, PARALLEL_MIN_NODES};
use crate::fluid::simd::simd_variants;
use crate::fluid::{Grid, ScalarField, VectorField};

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

/// Per interior z-plane, the sums that `row(first, &mut acc)` adds each row's nodes to, rows
/// in y order: one running sum per plane, node by node (the order of
/// [`crate::fluid::diagnostics::plane_sums`]); planes in parallel on grids large enough.
fn plane_running_sums<const K: usize>(
    grid: &Grid,
    row: impl Fn(usize, &mut [f64; K]) + Sync + Send,
) -> Vec<[f64; K]> {
    let [_, ny, nz] = grid.n();
    map_collect(nz, grid.len() >= PARALLEL_MIN_NODES, |z| {
        let mut acc = [0.0; K];
        for y in 0..ny {
            row(grid.interior_index(0, y, z), &mut acc);
        }
        acc
    })
}

/// What [`lagged_velocity`] reads: the arriving moments and the last step's forcing.
pub struct LaggedInputs<'a> {
    /// The arriving density ρ⁻.
    pub rho_minus: &'a ScalarField,
    /// The arriving momentum j⁻.
    pub j_minus: &'a VectorField,
    /// The last step's force density f^{n−1}.
    pub force: &'a VectorField,
    /// The last step's mass source f^φ.
    pub mass_source: &'a ScalarField,
    /// The last step's uniform compensating force F_c.
    pub uniform: [f64; 3],
}

/// One row of [`LaggedInputs`] (its `nx` values each).
struct LaggedRow<'a> {
    rho: &'a [f64],
    j: [&'a [f64]; 3],
    f: [&'a [f64]; 3],
    s: &'a [f64],
    uniform: [f64; 3],
}

/// `ρ* = ρ⁻ + f^φ/2` and `u* = (j⁻ + (f + F_c)/2)/ρ⁻` (scheme note §8.9, the lagged half
/// force) on one row, into `out = [ρ*, u*_x, u*_y, u*_z]` (the row's `nx` nodes each).
#[inline(always)]
fn lagged_row(r: &LaggedRow, out: [&mut [f64]; 4]) {
    let [rho_out, ux, uy, uz] = out;
    let nx = rho_out.len();
    let (rho, s) = (&r.rho[..nx], &r.s[..nx]);
    for x in 0..nx {
        rho_out[x] = rho[x] + 0.5 * s[x];
    }
    for (a, u) in [ux, uy, uz].into_iter().enumerate() {
        let (j, f, u) = (&r.j[a][..nx], &r.f[a][..nx], &mut u[..nx]);
        let c = r.uniform[a];
        for x in 0..nx {
            u[x] = (j[x] + 0.5 * (f[x] + c)) / rho[x];
        }
    }
}

simd_variants! {
    /// [`lagged_row`] compiled for each instruction-set level (the same bits at every level).
    lagged_row_variants ['a, 'b] (row: &'a LaggedRow<'a>, out: [&'b mut [f64]; 4]) {
        baseline: lagged_row(row, out),
        avx2: lagged_row(row, out),
        avx512: lagged_row(row, out),
    }
}

/// Step 1: `ρ*` and `u*` at every interior node from the arriving moments and the last
/// step's forcing (`lagged_row`), rows at instruction-set `level` (every level gives the
/// same bits; one this CPU lacks falls back to the baseline). The halo is not written.
pub fn lagged_velocity(
    grid: &Grid,
    inp: &LaggedInputs,
    level: SimdLevel,
    rho_star: &mut ScalarField,
    u_star: &mut VectorField,
) {
    let (nx, h) = (grid.n()[0], grid.halo());
    let level = level.supported_or_baseline();
    let [ux, uy, uz] = u_star.comp.each_mut().map(|c| c.as_mut_slice());
    for_rows_mut(grid, [&mut rho_star.data, ux, uy, uz], |row, first| {
        let r = LaggedRow {
            rho: row_of(&inp.rho_minus.data, first, nx),
            j: vector_row(inp.j_minus, first, nx),
            f: vector_row(inp.force, first, nx),
            s: row_of(&inp.mass_source.data, first, nx),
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

/// Step 4: the force density `f = F/φ_l` (Eq. 10) from the spread force `F` in `force`, in
/// place, with per interior z-plane the sums `[Σ F, Σ f, flag]` of `force_density_row`
/// (rows added in row order, [`plane_sums_rows_mut`]); rows at instruction-set `level`.
pub fn force_density(
    grid: &Grid,
    phi_p: &ScalarField,
    vf: bool,
    level: SimdLevel,
    force: &mut VectorField,
) -> Vec<[f64; 7]> {
    let (nx, h) = (grid.n()[0], grid.halo());
    let level = level.supported_or_baseline();
    plane_sums_rows_mut(
        grid,
        force.comp.each_mut().map(|c| c.as_mut_slice()),
        |row, first| {
            let phi = row_of(&phi_p.data, first, nx);
            let f = row.slices.each_mut().map(|s| &mut s[h..h + nx]);
            // SAFETY: `level` is supported by this CPU (`supported_or_baseline`)
            unsafe { force_density_variants::run(level, phi, vf, f) }
        },
    )
}

/// One row of what [`compensation_sums`] reads (its `nx` values each).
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

/// Step 6, the mass source's totals: per interior z-plane `Σ [(j⁻ + f/2)·f^φ/ρ⁻, f^φ/(2ρ⁻),
/// f^φ]`, the `A` and `B` of `Σ u f^φ = A + B F_c` with the node velocity of the collision
/// `u = (j⁻ + (f + F_c)/2)/ρ⁻` (scheme note §4 step 2), and the mass added (one running sum per
/// plane, node by node); rows at instruction-set `level`. The total-momentum compensation
/// solves for `F_c` with them (`Compensation::TotalMomentum`), and the step's budget takes
/// `Σ u f^φ` from them, so that no pass over the collision's node values is needed.
pub fn compensation_sums(
    grid: &Grid,
    mass_source: &ScalarField,
    rho_minus: &ScalarField,
    j_minus: &VectorField,
    force: &VectorField,
    level: SimdLevel,
) -> Vec<[f64; 5]> {
    let nx = grid.n()[0];
    let level = level.supported_or_baseline();
    plane_running_sums(grid, |first, acc| {
        let r = CompensationRow {
            s: row_of(&mass_source.data, first, nx),
            rho: row_of(&rho_minus.data, first, nx),
            j: vector_row(j_minus, first, nx),
            f: vector_row(force, first, nx),
        };
        // SAFETY: `level` is supported by this CPU (`supported_or_baseline`)
        unsafe { compensation_row_variants::run(level, &r, acc) }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::diagnostics::{plane_sums, source_plane_sums};
    use crate::fluid::Forcing;

    /// A grid whose rows are longer than one block and not a multiple of it, with every
    /// field filled with distinct values (ρ⁻ near 1, φ_p small, the rest of either sign).
    fn fields() -> (Grid, [ScalarField; 3], [VectorField; 2]) {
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
        let rho = scalar(1, 0.02, 1.0);
        let source = scalar(2, 1e-4, 0.0);
        let phi = scalar(3, 0.1, 0.06);
        let (j, f) = (vector(10), vector(20));
        (grid, [rho, source, phi], [j, f])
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
        let (grid, [rho, source, _], [j, f]) = fields();
        let uniform = [1e-5, -2e-5, 3e-6];
        let (nx, h) = (grid.n()[0], grid.halo());
        let mut want_rho = ScalarField::filled(&grid, 0.0);
        let mut want_u = VectorField::filled(&grid, [0.0; 3]);
        let [ux, uy, uz] = want_u.comp.each_mut().map(|c| c.as_mut_slice());
        for_rows_mut(&grid, [&mut want_rho.data, ux, uy, uz], |row, first| {
            for x in 0..nx {
                let i = first + x;
                row.slices[0][h + x] = rho.data[i] + 0.5 * source.data[i];
                for a in 0..3 {
                    row.slices[1 + a][h + x] =
                        (j.comp[a][i] + 0.5 * (f.comp[a][i] + uniform[a])) / rho.data[i];
                }
            }
        });
        let inp = LaggedInputs {
            rho_minus: &rho,
            j_minus: &j,
            force: &f,
            mass_source: &source,
            uniform,
        };
        for level in levels() {
            let mut got_rho = ScalarField::filled(&grid, 0.0);
            let mut got_u = VectorField::filled(&grid, [0.0; 3]);
            lagged_velocity(&grid, &inp, level, &mut got_rho, &mut got_u);
            assert_eq!(bits(&got_rho.data), bits(&want_rho.data), "{level:?}");
            for a in 0..3 {
                assert_eq!(bits(&got_u.comp[a]), bits(&want_u.comp[a]), "{level:?}");
            }
        }
    }

    /// The per-node force density and its sums (the step's former loop), for comparison.
    fn force_density_by_node(
        grid: &Grid,
        phi_p: &ScalarField,
        vf: bool,
        force: &mut VectorField,
    ) -> Vec<[f64; 7]> {
        let (nx, h) = (grid.n()[0], grid.halo());
        plane_sums_rows_mut(
            grid,
            force.comp.each_mut().map(|c| c.as_mut_slice()),
            |row, first| {
                let mut acc = [0.0f64; 7];
                for x in 0..nx {
                    let phi_l = 1.0 - phi_p.data[first + x];
                    if phi_l.is_nan() || phi_l <= 0.0 {
                        acc[6] = 1.0;
                        continue;
                    }
                    for a in 0..3 {
                        let raw = row.slices[a][h + x];
                        acc[a] += raw;
                        let f = if vf { raw / phi_l } else { raw };
                        row.slices[a][h + x] = f;
                        acc[3 + a] += f;
                    }
                }
                acc
            },
        )
    }

    /// The rows of step 4 give, at every level, with and without the volume-fraction terms
    /// and with nodes that have no liquid (φ_p = 1, NaN), the bits of the per-node loop.
    #[test]
    fn force_density_equals_the_node_formula_at_every_level() {
        let (grid, [_, _, mut phi], [_, f]) = fields();
        for (dry, vf) in [(false, true), (false, false), (true, true), (true, false)] {
            if dry {
                phi.data[grid.interior_index(3, 1, 2)] = 1.0;
                phi.data[grid.interior_index(30, 4, 5)] = f64::NAN;
            }
            let mut want = f.clone();
            let want_sums = force_density_by_node(&grid, &phi, vf, &mut want);
            assert_eq!(want_sums.iter().any(|s| s[6] != 0.0), dry);
            for level in levels() {
                let mut got = f.clone();
                let got_sums = force_density(&grid, &phi, vf, level, &mut got);
                let flat = |s: &[[f64; 7]]| bits(&s.concat());
                assert_eq!(flat(&got_sums), flat(&want_sums), "{level:?} {vf} {dry}");
                for a in 0..3 {
                    assert_eq!(bits(&got.comp[a]), bits(&want.comp[a]), "{level:?}");
                }
            }
        }
    }

    /// The sums of the total-momentum compensation give, at every level, the bits of the
    /// per-node sums over [`plane_sums`].
    #[test]
    fn compensation_sums_equal_the_node_formula_at_every_level() {
        let (grid, [rho, source, _], [j, f]) = fields();
        let want = plane_sums(&grid, |i| {
            let (s, r) = (source.data[i], rho.data[i]);
            let a: [f64; 3] = std::array::from_fn(|c| (j.comp[c][i] + 0.5 * f.comp[c][i]) * s / r);
            [a[0], a[1], a[2], 0.5 * s / r, s]
        });
        for level in levels() {
            let got = compensation_sums(&grid, &source, &rho, &j, &f, level);
            assert_eq!(bits(&got.concat()), bits(&want.concat()), "{level:?}");
        }
    }

    /// `A + B F_c` from the sums is the mass source's momentum `Σ u f^φ` of
    /// [`source_plane_sums`] with the collision's node velocity `u = (j⁻ + (f + F_c)/2)/ρ⁻`,
    /// up to the round-off of the two summation orders, and the fifth sum is `Σ f^φ`.
    #[test]
    fn compensation_sums_give_the_source_momentum_at_every_level() {
        let (grid, [rho, source, _], [j, f]) = fields();
        let uniform = [1e-5, -2e-5, 3e-6];
        let mut u = VectorField::filled(&grid, [0.0; 3]);
        for i in 0..grid.len() {
            for c in 0..3 {
                u.comp[c][i] = (j.comp[c][i] + 0.5 * (f.comp[c][i] + uniform[c])) / rho.data[i];
            }
        }
        let forcing = Forcing {
            force: None,
            uniform_force: [0.0; 3],
            mass_source: Some(&source),
        };
        let want: [f64; 4] = source_plane_sums(&grid, &u, &forcing)
            .iter()
            .fold([0.0; 4], |t, p| std::array::from_fn(|k| t[k] + p[k]));
        let scale: f64 = source.data.iter().map(|s| s.abs()).sum();
        for level in levels() {
            let planes = compensation_sums(&grid, &source, &rho, &j, &f, level);
            let t: [f64; 5] = planes
                .iter()
                .fold([0.0; 5], |t, p| std::array::from_fn(|k| t[k] + p[k]));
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
