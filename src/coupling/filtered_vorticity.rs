//! The vorticity the lift samples with `lift_vorticity = "oseen_filtered"` (issue #17; not in
//! the paper): the curl of u* after a Gaussian filter of width σ = ν/V_t, the Oseen length.
//!
//! Why: Saffman's (1965) lift, and Mei's and McLaughlin's corrections of it, are the force on a
//! sphere in a shear that is uniform over the Saffman length `√(ν/|ω|)`, which for ε ≳ 1 lies
//! inside the Oseen length. A neighbour's disturbance varies over the separation instead, and
//! inside the Oseen length its effect on the particle is the regular O(Re) inertial interaction,
//! which the lattice resolves (`particles/lift/*`). Filtering at the Oseen length keeps the lift
//! of the shear that is coherent over that length (the suspension's large-scale flow) and drops
//! the neighbours' grid-scale shear.
//!
//! In Fourier space on the periodic box: `ω̂(k) = i s(k) × û(k) G(k)`, with `s_a = sin k_a`
//! the symbol of the central differences that the unfiltered vorticity uses (so σ = 0 gives it
//! back to round-off) and `G = exp(−|k|²σ²/2)`. The transforms are rustfft's, one axis at a
//! time in a fixed order, each line alone: the result is the same on any thread count.

use crate::fluid::{Grid, VectorField};
use rayon::prelude::*;
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// The filter and its plans for one box.
#[derive(Clone)]
pub struct VorticityFilter {
    n: [usize; 3],
    sigma: f64,
    plans: [Arc<dyn Fft<f64>>; 3],
    inverse: [Arc<dyn Fft<f64>>; 3],
    /// `sin k_a` at each wave number of axis `a`: the central difference's symbol.
    sines: [Vec<f64>; 3],
    /// `G(k)/N` at each wave vector (x fastest): the Gaussian with the inverse transform's
    /// normalisation, computed once (it depends on the box and σ only).
    gauss: Vec<f64>,
}

impl std::fmt::Debug for VorticityFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VorticityFilter")
            .field("n", &self.n)
            .field("sigma", &self.sigma)
            .finish()
    }
}

/// The wave number of Fourier index `m` on an axis of `n` nodes, in (−π, π].
fn wave_number(m: usize, n: usize) -> f64 {
    let m = if m <= n / 2 {
        m as f64
    } else {
        m as f64 - n as f64
    };
    2.0 * std::f64::consts::PI * m / n as f64
}

impl VorticityFilter {
    /// A filter of width `sigma` (lattice units) for a periodic box of `n` nodes per axis.
    pub fn new(n: [usize; 3], sigma: f64) -> Self {
        let mut planner = FftPlanner::new();
        let [nx, ny, nz] = n;
        let waves = n.map(|m| (0..m).map(|i| wave_number(i, m)).collect::<Vec<_>>());
        let norm = 1.0 / (nx * ny * nz) as f64;
        let mut gauss = Vec::with_capacity(nx * ny * nz);
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let k = [waves[0][x], waves[1][y], waves[2][z]];
                    gauss.push(
                        (-0.5 * sigma * sigma * (k[0] * k[0] + k[1] * k[1] + k[2] * k[2])).exp()
                            * norm,
                    );
                }
            }
        }
        Self {
            n,
            sigma,
            plans: n.map(|m| planner.plan_fft_forward(m)),
            inverse: n.map(|m| planner.plan_fft_inverse(m)),
            sines: waves.map(|w| w.iter().map(|k| k.sin()).collect()),
            gauss,
        }
    }

    /// Its width σ.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// In-place transform of `data` (x fastest) along every axis, with `scratch` of the same
    /// length. Each line is transformed alone by the axis's plan (rustfft transforms a buffer
    /// of several lines line by line), whatever the thread that takes it, so the result does
    /// not depend on the thread count.
    fn transform(
        &self,
        data: &mut [Complex<f64>],
        scratch: &mut [Complex<f64>],
        plans: &[Arc<dyn Fft<f64>>; 3],
    ) {
        let [nx, ny, nz] = self.n;
        let plane = nx * ny;
        // x: contiguous lines, a z-plane of them per task
        data.par_chunks_mut(plane).for_each(|p| plans[0].process(p));
        // y: each z-plane transposed into x-major lines, transformed, transposed back
        data.par_chunks_mut(plane)
            .zip(scratch.par_chunks_mut(plane))
            .for_each(|(p, t)| {
                for y in 0..ny {
                    for x in 0..nx {
                        t[x * ny + y] = p[y * nx + x];
                    }
                }
                plans[1].process(t);
                for y in 0..ny {
                    for x in 0..nx {
                        p[y * nx + x] = t[x * ny + y];
                    }
                }
            });
        // z: the columns gathered into `scratch` (column c at c·nz), a y-row of them per
        // task, transformed, and scattered back plane by plane
        {
            let data = &*data;
            scratch
                .par_chunks_mut(nx * nz)
                .enumerate()
                .for_each(|(y, t)| {
                    for x in 0..nx {
                        let c = y * nx + x;
                        for z in 0..nz {
                            t[x * nz + z] = data[z * plane + c];
                        }
                    }
                    plans[2].process(t);
                });
        }
        let scratch = &*scratch;
        data.par_chunks_mut(plane).enumerate().for_each(|(z, p)| {
            for (c, v) in p.iter_mut().enumerate() {
                *v = scratch[c * nz + z];
            }
        });
    }

    /// The filtered vorticity of `u` at the interior nodes into `out` (halos untouched): a
    /// whole box.
    pub fn vorticity(&self, grid: &Grid, u: &VectorField, out: &mut VectorField) {
        assert_eq!(grid.n(), self.n, "the filter belongs to another box");
        let (xy, w) = self.filtered(|x, y, z| {
            let i = grid.interior_index(x, y, z);
            [u.comp[0][i], u.comp[1][i], u.comp[2][i]]
        });
        unpack(grid, 0, &xy, &w, out);
    }

    /// The same on the slab of `rank` in a z-decomposition of the box (`bounds` as
    /// [`crate::coupling::decomposition::slab_bounds`]), with `all_gather` the communicator's
    /// (every rank's values in rank order, on every rank; collective). Every rank gathers the
    /// whole u* (three doubles per node) and transforms the whole box, the same transforms in
    /// the same order as on one rank, so the bits do not depend on the rank count (on ranks of
    /// one CPU kind: rustfft picks its SIMD code at run time); it keeps its own planes. Every
    /// rank thus repeats the whole box's work and holds about 12 doubles per node of the whole
    /// box: at the paper's 50³ the filter adds about 9 ms to a 24 ms step (2 threads); a
    /// distributed transform would divide it for large boxes.
    pub fn vorticity_on_slab(
        &self,
        grid: &Grid,
        u: &VectorField,
        out: &mut VectorField,
        bounds: &[usize],
        rank: usize,
        all_gather: impl FnOnce(&[f64]) -> Vec<f64>,
    ) {
        let [nx, ny, nz] = self.n;
        let (z0, z1) = (bounds[rank], bounds[rank + 1]);
        assert!(
            grid.global() == self.n
                && grid.n() == [nx, ny, z1 - z0]
                && grid.origin()[2] == z0
                && bounds.last() == Some(&nz),
            "the filter belongs to another box or decomposition"
        );
        let plane = nx * ny;
        // this slab's u*: component by component, each plane by plane, x fastest
        let mut local = Vec::with_capacity(3 * plane * (z1 - z0));
        for comp in &u.comp {
            for z in 0..z1 - z0 {
                for y in 0..ny {
                    for x in 0..nx {
                        local.push(comp[grid.interior_index(x, y, z)]);
                    }
                }
            }
        }
        let all = all_gather(&local);
        assert_eq!(all.len(), 3 * plane * nz, "every rank sends its slab");
        // where plane z of component a lies in `all`
        let rank_of: Vec<usize> = (0..nz)
            .map(|z| bounds.partition_point(|&b| b <= z) - 1)
            .collect();
        let (xy, w) = self.filtered(|x, y, z| {
            let r = rank_of[z];
            let (lo, hi) = (bounds[r], bounds[r + 1]);
            let first = 3 * plane * lo + (z - lo) * plane + y * nx + x;
            [0, 1, 2].map(|a| all[first + a * (hi - lo) * plane])
        });
        unpack(grid, z0, &xy, &w, out);
    }

    /// The filtered vorticity of the field `sample(x, y, z) = u` of the whole box:
    /// `(ω_x + i ω_y, ω_z + i·0)` at every node of the box, x fastest.
    ///
    /// The fields are real, so two of them share one complex transform: `Z = F[u_x + i u_y]`
    /// gives `û_x = (Z(k) + Z(−k)*)/2` and `û_y = (Z(k) − Z(−k)*)/(2i)`, and the inverse of
    /// `ω̂_x + i ω̂_y` is `ω_x + i ω_y`: four transforms instead of six.
    fn filtered(
        &self,
        sample: impl Fn(usize, usize, usize) -> [f64; 3] + Sync,
    ) -> (Vec<Complex<f64>>, Vec<Complex<f64>>) {
        let [nx, ny, nz] = self.n;
        let plane = nx * ny;
        let total = plane * nz;
        let zero = Complex::new(0.0, 0.0);
        let mut scratch = vec![zero; total];
        // z = u_x + i u_y and w = u_z, x fastest
        let mut z_hat = vec![zero; total];
        let mut w_hat = vec![zero; total];
        z_hat
            .par_chunks_mut(plane)
            .zip(w_hat.par_chunks_mut(plane))
            .enumerate()
            .for_each(|(z, (pz, pw))| {
                for y in 0..ny {
                    for x in 0..nx {
                        let u = sample(x, y, z);
                        pz[y * nx + x] = Complex::new(u[0], u[1]);
                        pw[y * nx + x] = Complex::new(u[2], 0.0);
                    }
                }
            });
        self.transform(&mut z_hat, &mut scratch, &self.plans);
        self.transform(&mut w_hat, &mut scratch, &self.plans);
        // ω̂ = i s × û G/N: ω̂_x + i ω̂_y into `xy_hat`, ω̂_z over ŵ (node-local there)
        let mut xy_hat = vec![zero; total];
        let [sx, sy, sz] = &self.sines;
        let z_hat = &z_hat;
        let i_unit = Complex::new(0.0, 1.0);
        xy_hat
            .par_chunks_mut(plane)
            .zip(w_hat.par_chunks_mut(plane))
            .zip(self.gauss.par_chunks(plane))
            .enumerate()
            .for_each(|(z, ((pxy, pw), g))| {
                let zm = (nz - z) % nz;
                for y in 0..ny {
                    let ym = (ny - y) % ny;
                    for x in 0..nx {
                        let xm = (nx - x) % nx;
                        let j = y * nx + x;
                        let zk = z_hat[z * plane + j];
                        let zc = z_hat[(zm * ny + ym) * nx + xm].conj();
                        let ux = (zk + zc) * 0.5;
                        let uy = (zk - zc) * Complex::new(0.0, -0.5);
                        let uz = pw[j];
                        let s = [sx[x], sy[y], sz[z]];
                        // i s × û, each component times G/N
                        let wx = (uz * s[1] - uy * s[2]) * i_unit * g[j];
                        let wy = (ux * s[2] - uz * s[0]) * i_unit * g[j];
                        let wz = (uy * s[0] - ux * s[1]) * i_unit * g[j];
                        pxy[j] = wx + wy * i_unit;
                        pw[j] = wz;
                    }
                }
            });
        self.transform(&mut xy_hat, &mut scratch, &self.inverse);
        self.transform(&mut w_hat, &mut scratch, &self.inverse);
        (xy_hat, w_hat)
    }
}

/// Writes the box's planes `z0 .. z0 + grid.n()[2]` of the filtered vorticity (`xy`, `w` as
/// [`VorticityFilter::filtered`] returns them) at `grid`'s interior nodes.
fn unpack(grid: &Grid, z0: usize, xy: &[Complex<f64>], w: &[Complex<f64>], out: &mut VectorField) {
    let [nx, ny, nz] = grid.n();
    let alloc_plane = grid.plane_len();
    let halo = grid.halo();
    let [ox, oy, oz] = &mut out.comp;
    ox.par_chunks_mut(alloc_plane)
        .zip(oy.par_chunks_mut(alloc_plane))
        .zip(oz.par_chunks_mut(alloc_plane))
        .enumerate()
        .for_each(|(zp, ((px, py), pz))| {
            let Some(z) = zp.checked_sub(halo).filter(|&z| z < nz) else {
                return;
            };
            let base = zp * alloc_plane;
            for y in 0..ny {
                for x in 0..nx {
                    let i = grid.interior_index(x, y, z) - base;
                    let j = ((z0 + z) * ny + y) * nx + x;
                    px[i] = xy[j].re;
                    py[i] = xy[j].im;
                    pz[i] = w[j].re;
                }
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coupling::grid_ops::vorticity;
    use crate::coupling::mapping::fill_halo;

    /// σ = 0 gives the central-difference vorticity back; a shear wave u_z = U sin(kx) is
    /// filtered to `ω_y = −U sin(k) cos(kx) e^{−k²σ²/2}` exactly.
    #[test]
    fn filtered_vorticity_of_a_shear_wave_and_the_unfiltered_limit() {
        let grid = Grid::periodic_box([12, 10, 8]);
        let pairs = grid.periodic_halo_pairs();
        let mut u = VectorField::from_fn(&grid, |x| {
            let [a, b, c] = x.map(|v| v as f64);
            [
                (0.5 * b + 0.3 * c).sin(),
                (0.7 * a).cos() * 0.5,
                (0.2 * a + b).sin(),
            ]
        });
        for a in 0..3 {
            fill_halo(&mut u.comp[a], &pairs);
        }
        let mut direct = VectorField::filled(&grid, [0.0; 3]);
        vorticity(&grid, &u, &mut direct);
        let mut spectral = VectorField::filled(&grid, [0.0; 3]);
        VorticityFilter::new(grid.n(), 0.0).vorticity(&grid, &u, &mut spectral);
        for i in grid
            .interior()
            .map(|x| grid.interior_index(x[0], x[1], x[2]))
        {
            for a in 0..3 {
                assert!((direct.comp[a][i] - spectral.comp[a][i]).abs() < 1e-13);
            }
        }
        let k = 2.0 * std::f64::consts::PI / 12.0;
        let wave = VectorField::from_fn(&grid, |x| [0.0, 0.0, 1e-3 * (k * x[0] as f64).sin()]);
        let sigma = 2.5;
        let mut w = VectorField::filled(&grid, [0.0; 3]);
        VorticityFilter::new(grid.n(), sigma).vorticity(&grid, &wave, &mut w);
        for x in grid.interior() {
            let i = grid.interior_index(x[0], x[1], x[2]);
            let expected =
                -1e-3 * k.sin() * (k * x[0] as f64).cos() * (-0.5 * k * k * sigma * sigma).exp();
            assert!(
                (w.comp[1][i] - expected).abs() < 1e-17,
                "{} {expected}",
                w.comp[1][i]
            );
            assert!(w.comp[0][i].abs() < 1e-18 && w.comp[2][i].abs() < 1e-18);
        }
        // waves along y and z (G of each axis): u = U [sin(k_y y), sin(k_z z), 0] gives
        // ω_x = −U sin k_z cos(k_z z) G(k_z), ω_y = 0, ω_z = −U sin k_y cos(k_y y) G(k_y)
        let (ky, kz) = (
            2.0 * std::f64::consts::PI / 10.0,
            2.0 * std::f64::consts::PI / 8.0,
        );
        let waves = VectorField::from_fn(&grid, |x| {
            [
                1e-3 * (ky * x[1] as f64).sin(),
                1e-3 * (kz * x[2] as f64).sin(),
                0.0,
            ]
        });
        VorticityFilter::new(grid.n(), sigma).vorticity(&grid, &waves, &mut w);
        let gauss = |k: f64| (-0.5 * k * k * sigma * sigma).exp();
        for x in grid.interior() {
            let i = grid.interior_index(x[0], x[1], x[2]);
            let wx = -1e-3 * kz.sin() * (kz * x[2] as f64).cos() * gauss(kz);
            let wz = -1e-3 * ky.sin() * (ky * x[1] as f64).cos() * gauss(ky);
            assert!((w.comp[0][i] - wx).abs() < 1e-17, "{} {wx}", w.comp[0][i]);
            assert!(w.comp[1][i].abs() < 1e-18);
            assert!((w.comp[2][i] - wz).abs() < 1e-17, "{} {wz}", w.comp[2][i]);
        }
    }

    /// The transforms split lines over threads, never a line: one and three workers give the
    /// same bits.
    #[test]
    fn filtered_vorticity_does_not_depend_on_the_thread_count() {
        let grid = Grid::periodic_box([14, 9, 11]);
        let u = VectorField::from_fn(&grid, |x| {
            let [a, b, c] = x.map(|v| v as f64);
            [
                (0.4 * a * b).sin(),
                (0.3 * c + a).cos(),
                (0.9 * b - c).sin(),
            ]
        });
        let filter = VorticityFilter::new(grid.n(), 1.7);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a pool");
            let mut w = VectorField::filled(&grid, [0.0; 3]);
            pool.install(|| filter.vorticity(&grid, &u, &mut w));
            w
        };
        let (one, three) = (run(1), run(3));
        for a in 0..3 {
            assert!(one.comp[a]
                .iter()
                .zip(three.comp[a].iter())
                .all(|(p, q)| p.to_bits() == q.to_bits()));
        }
    }

    /// On the slabs of three ranks (planes 0–1, 2–5, 6–7), each with the others' slabs from a
    /// gather in rank order, every interior node gets the whole box's bits.
    #[test]
    fn slabs_get_the_whole_box_bits() {
        let global = [12, 10, 8];
        let bounds = [0, 2, 6, 8];
        let field = |x: [usize; 3]| {
            let [a, b, c] = x.map(|v| v as f64);
            [
                (0.4 * a * b).sin(),
                (0.3 * c + a).cos(),
                (0.9 * b - c).sin(),
            ]
        };
        let whole_grid = Grid::periodic_box(global);
        let filter = VorticityFilter::new(global, 1.9);
        let mut whole = VectorField::filled(&whole_grid, [0.0; 3]);
        filter.vorticity(
            &whole_grid,
            &VectorField::from_fn(&whole_grid, field),
            &mut whole,
        );
        let slabs: Vec<Grid> = (0..3)
            .map(|r| Grid::z_slab(global, bounds[r], bounds[r + 1] - bounds[r]))
            .collect();
        // what each rank sends: component by component, plane by plane, x fastest
        let gathered: Vec<f64> = slabs
            .iter()
            .flat_map(|g| {
                (0..3).flat_map(move |a| {
                    (0..g.n()[2]).flat_map(move |z| {
                        (0..g.n()[1]).flat_map(move |y| {
                            (0..g.n()[0]).map(move |x| field(g.global_coordinates([x, y, z]))[a])
                        })
                    })
                })
            })
            .collect();
        for (r, g) in slabs.iter().enumerate() {
            let u = VectorField::from_fn(g, field);
            let mut w = VectorField::filled(g, [0.0; 3]);
            filter.vorticity_on_slab(g, &u, &mut w, &bounds, r, |local| {
                let start = 3 * 12 * 10 * bounds[r];
                assert_eq!(local, &gathered[start..start + local.len()]);
                gathered.clone()
            });
            for x in g.interior() {
                let [gx, gy, gz] = g.global_coordinates(x);
                let (i, k) = (
                    g.interior_index(x[0], x[1], x[2]),
                    whole_grid.interior_index(gx, gy, gz),
                );
                for a in 0..3 {
                    assert_eq!(w.comp[a][i].to_bits(), whole.comp[a][k].to_bits());
                }
            }
        }
    }
}
