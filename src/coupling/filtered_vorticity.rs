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
//! time in a fixed order, on one thread: the result is the same on any thread count.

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
}

impl std::fmt::Debug for VorticityFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VorticityFilter")
            .field("n", &self.n)
            .field("sigma", &self.sigma)
            .finish()
    }
}

impl VorticityFilter {
    /// A filter of width `sigma` (lattice units) for a periodic box of `n` nodes per axis.
    pub fn new(n: [usize; 3], sigma: f64) -> Self {
        let mut planner = FftPlanner::new();
        Self {
            n,
            sigma,
            plans: n.map(|m| planner.plan_fft_forward(m)),
            inverse: n.map(|m| planner.plan_fft_inverse(m)),
        }
    }

    /// Its width σ.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// In-place transform of `data` (x fastest) along every axis. The lines of an axis are
    /// independent and each is transformed alone, so spreading them over threads changes no
    /// bit.
    fn transform(&self, data: &mut [Complex<f64>], plans: &[Arc<dyn Fft<f64>>; 3]) {
        let [nx, ny, nz] = self.n;
        // x: contiguous lines
        data.par_chunks_mut(nx)
            .for_each(|line| plans[0].process(line));
        // y: lines with stride nx inside each z-plane
        data.par_chunks_mut(nx * ny).for_each(|plane| {
            let mut line = vec![Complex::new(0.0, 0.0); ny];
            for x in 0..nx {
                for (y, v) in line.iter_mut().enumerate() {
                    *v = plane[y * nx + x];
                }
                plans[1].process(&mut line);
                for (y, v) in line.iter().enumerate() {
                    plane[y * nx + x] = *v;
                }
            }
        });
        // z: columns gathered, transformed, scattered back
        let plane = nx * ny;
        let columns: Vec<Vec<Complex<f64>>> = (0..plane)
            .into_par_iter()
            .map(|c| {
                let mut line: Vec<Complex<f64>> = (0..nz).map(|z| data[z * plane + c]).collect();
                plans[2].process(&mut line);
                line
            })
            .collect();
        for (c, line) in columns.iter().enumerate() {
            for (z, v) in line.iter().enumerate() {
                data[z * plane + c] = *v;
            }
        }
    }

    /// The filtered vorticity of `u` at the interior nodes into `out` (halos untouched).
    pub fn vorticity(&self, grid: &Grid, u: &VectorField, out: &mut VectorField) {
        let [nx, ny, nz] = self.n;
        assert_eq!(grid.n(), self.n, "the filter belongs to another box");
        let total = nx * ny * nz;
        let mut hat: Vec<Vec<Complex<f64>>> = (0..3)
            .map(|a| {
                let mut d = vec![Complex::new(0.0, 0.0); total];
                for z in 0..nz {
                    for y in 0..ny {
                        for x in 0..nx {
                            let i = grid.interior_index(x, y, z);
                            d[(z * ny + y) * nx + x] = Complex::new(u.comp[a][i], 0.0);
                        }
                    }
                }
                self.transform(&mut d, &self.plans);
                d
            })
            .collect();
        let wave = |m: usize, n: usize| {
            let m = if m <= n / 2 {
                m as f64
            } else {
                m as f64 - n as f64
            };
            2.0 * std::f64::consts::PI * m / n as f64
        };
        let norm = 1.0 / total as f64;
        let mut omega: Vec<Vec<Complex<f64>>> = vec![vec![Complex::new(0.0, 0.0); total]; 3];
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let j = (z * ny + y) * nx + x;
                    let k = [wave(x, nx), wave(y, ny), wave(z, nz)];
                    let g = (-0.5
                        * self.sigma
                        * self.sigma
                        * (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]))
                        .exp()
                        * norm;
                    let s = k.map(|v| Complex::new(0.0, v.sin()));
                    let uh = [hat[0][j], hat[1][j], hat[2][j]];
                    // ω = i s × û
                    omega[0][j] = (s[1] * uh[2] - s[2] * uh[1]) * g;
                    omega[1][j] = (s[2] * uh[0] - s[0] * uh[2]) * g;
                    omega[2][j] = (s[0] * uh[1] - s[1] * uh[0]) * g;
                }
            }
        }
        hat.clear();
        for (a, w) in omega.iter_mut().enumerate() {
            self.transform(w, &self.inverse);
            for z in 0..nz {
                for y in 0..ny {
                    for x in 0..nx {
                        out.comp[a][grid.interior_index(x, y, z)] = w[(z * ny + y) * nx + x].re;
                    }
                }
            }
        }
    }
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
    }
}
