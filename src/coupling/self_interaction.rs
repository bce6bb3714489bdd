//! Correction of the self-induced velocity (issue #3 item 6; not in the paper).
//!
//! A point force distributed with the weights of Eq. (18) disturbs the fluid in the eight
//! nodes around the particle, and the particle then samples that disturbance with the same
//! weights: it partly "sees itself", and settles faster than `V_t` by `f Λ c(ξ)` (validation
//! note Table B; `Λ = d_p/h`, `ξ` the position in the cell). The coefficient depends on the
//! lattice and the collision operator, so it is calibrated here on *this* scheme:
//!
//! * the steady linear response of the scheme to a point force is computed exactly in Fourier
//!   space — the one-step map of Appendix A linearised about a uniform stream `U₀` (the fluid
//!   velocity relative to the particle; Oseen effects at finite grid Reynolds number), in a
//!   periodic box of the run's size with the compensating uniform force (the k = 0 mode
//!   removed) — giving the node-velocity response `R(r)` at the 27 node offsets `r ∈ {−1,0,1}³`;
//! * the periodic images are physics (Hasimoto), not error, so their Stokes part
//!   `−2.8373/(6πμL)` is added back: `R_loc = R_L + 2.8373/(6πμL)`;
//! * a particle at stencil weights `w_j` that gave the fluid the force `F` last step sees its
//!   own disturbance `u_self = Σ_jk w_j w_k R_loc(x_j − x_k) F`, and its own volume
//!   `φ_self = V_p Σ_j w_j²`; both are subtracted from what it samples.
//!
//! The correction is exact for a steady Stokes particle at a fixed position; for a settling
//! particle it is quasi-steady (the cell position changes on the time scale h/V).

use super::mapping::Stencil;
use crate::fluid::collision::{collide, node_values, SchemeParams};
use crate::lattice::moments::{
    moments_to_populations, populations_to_moments, J, NM, PI, PI_PAIRS,
};
use crate::lattice::{C, Q};
use crate::particles::motion::FluidSample;
use nalgebra::{Complex, SMatrix};
use rayon::prelude::*;
use std::f64::consts::PI as PI_F64;

/// Hasimoto's (1959) self-image coefficient of a simple cubic array: the image velocity at a
/// point force in a periodic box of side L is `−2.8373 F/(6πμL)` (validation note Table B).
pub const HASIMOTO: f64 = 2.8373;

type C18 = SMatrix<Complex<f64>, Q, Q>;
type C18x3 = SMatrix<Complex<f64>, Q, 3>;

/// The calibrated self-interaction of a point particle on this lattice.
#[derive(Clone, Debug, PartialEq)]
pub struct SelfInteraction {
    /// `R_loc(r)` for `r = (dx, dy, dz) ∈ {−1,0,1}³`, index `(dz+1)·9 + (dy+1)·3 + (dx+1)`;
    /// `R[r][a][b]` = velocity component a per unit force component b.
    response: Vec<[[f64; 3]; 3]>,
}

impl SelfInteraction {
    /// Calibrates on a periodic box of `n` nodes per side for the scheme `params`, linearised
    /// about the uniform fluid velocity `base_flow` relative to the particle.
    pub fn calibrate(params: &SchemeParams, n: usize, base_flow: [f64; 3], rho_l: f64) -> Self {
        let mut response = periodic_response(params, n, base_flow);
        let image = HASIMOTO / (6.0 * PI_F64 * rho_l * params.nu * n as f64);
        for r in &mut response {
            for a in 0..3 {
                r[a][a] += image;
            }
        }
        Self { response }
    }

    /// The response at node offset `r` (each component in −1..=1).
    pub fn response(&self, r: [i32; 3]) -> [[f64; 3]; 3] {
        self.response[offset_index(r)]
    }

    /// The self-mobility at a stencil: `M = Σ_jk w_j w_k R_loc(x_j − x_k)`.
    pub fn mobility(&self, st: &Stencil) -> [[f64; 3]; 3] {
        let mut m = [[0.0; 3]; 3];
        for j in 0..8 {
            for k in 0..8 {
                let dj = corner(j);
                let dk = corner(k);
                let r = self.response([dj[0] - dk[0], dj[1] - dk[1], dj[2] - dk[2]]);
                let w = st.w[j] * st.w[k];
                for a in 0..3 {
                    for b in 0..3 {
                        m[a][b] += w * r[a][b];
                    }
                }
            }
        }
        m
    }

    /// Removes a particle's own disturbance from its sample: `own_force` is the force it gave
    /// the fluid in the last step, `volume` its volume `V_p` (in units of `V_l = h³`).
    pub fn correct(
        &self,
        st: &Stencil,
        own_force: [f64; 3],
        volume: f64,
        sample: &mut FluidSample,
    ) {
        let m = self.mobility(st);
        for a in 0..3 {
            sample.u[a] -= (0..3).map(|b| m[a][b] * own_force[b]).sum::<f64>();
        }
        sample.phi -= volume * st.self_overlap();
    }
}

fn corner(k: usize) -> [i32; 3] {
    [(k & 1) as i32, ((k >> 1) & 1) as i32, ((k >> 2) & 1) as i32]
}

fn offset_index(r: [i32; 3]) -> usize {
    assert!(
        r.iter().all(|v| (-1..=1).contains(v)),
        "offset {r:?} outside the stencil"
    );
    ((r[2] + 1) * 9 + (r[1] + 1) * 3 + (r[0] + 1)) as usize
}

/// The exact steady node-velocity response of the periodic lattice (`n³`, compensating force,
/// no image subtraction) to a unit point force at a node, at the 27 offsets.
pub fn periodic_response(
    params: &SchemeParams,
    n: usize,
    base_flow: [f64; 3],
) -> Vec<[[f64; 3]; 3]> {
    let lin = Linearisation::new(params, base_flow);
    let nf = n as f64;
    let per_plane: Vec<Vec<[[f64; 3]; 3]>> = (0..n)
        .into_par_iter()
        .map(|kz| {
            let mut acc = vec![[[0.0; 3]; 3]; 27];
            for ky in 0..n {
                for kx in 0..n {
                    if kx == 0 && ky == 0 && kz == 0 {
                        continue; // removed by the compensating uniform force
                    }
                    let k = [kx, ky, kz].map(|m| 2.0 * PI_F64 * m as f64 / nf);
                    let g = lin.velocity_response(k);
                    for (o, out) in acc.iter_mut().enumerate() {
                        let r = [
                            (o % 3) as f64 - 1.0,
                            ((o / 3) % 3) as f64 - 1.0,
                            (o / 9) as f64 - 1.0,
                        ];
                        let phase =
                            Complex::from_polar(1.0, k[0] * r[0] + k[1] * r[1] + k[2] * r[2]);
                        for a in 0..3 {
                            for b in 0..3 {
                                out[a][b] += (g[a][b] * phase).re;
                            }
                        }
                    }
                }
            }
            acc
        })
        .collect();
    let mut total = vec![[[0.0; 3]; 3]; 27];
    for plane in per_plane {
        for (t, p) in total.iter_mut().zip(plane) {
            for a in 0..3 {
                for b in 0..3 {
                    t[a][b] += p[a][b];
                }
            }
        }
    }
    let norm = 1.0 / (nf * nf * nf);
    total
        .iter()
        .map(|r| r.map(|row| row.map(|v| v * norm)))
        .collect()
}

/// The scheme of Appendix A linearised about a uniform stream: one step maps the arriving
/// populations `δN` and a force `f` to `δN' = S(k)·(M δN + B f)` with `S = diag(e^{−ik·c_i})`
/// (propagation), and the node velocity is `u = U·δN + W·f`.
struct Linearisation {
    m: SMatrix<f64, Q, Q>,
    b: SMatrix<f64, Q, 3>,
    u_of_n: SMatrix<f64, 3, Q>,
    u_of_f: SMatrix<f64, 3, 3>,
}

impl Linearisation {
    /// Jacobians of the implemented collision (`collide`, `node_values`) by central
    /// differences about the uniform state with velocity `u0` (exact at `u0 = 0`, where the
    /// map is linear in the perturbation).
    fn new(params: &SchemeParams, u0: [f64; 3]) -> Self {
        let p = moments_to_populations();
        let d = populations_to_moments();
        let mut base = [0.0; NM];
        for a in 0..3 {
            base[J[a]] = u0[a];
        }
        for (m, &(a, b)) in PI_PAIRS.iter().enumerate() {
            base[PI[m]] = u0[a] * u0[b];
        }
        let eps = 1e-6;
        let post = |alpha: [f64; NM], f: [f64; 3]| {
            let mut a = alpha;
            collide(&mut a, f, 0.0, params);
            a
        };
        let mut jac = SMatrix::<f64, Q, Q>::zeros();
        let mut u_alpha = SMatrix::<f64, 3, Q>::zeros();
        for k in 0..NM {
            let (mut plus, mut minus) = (base, base);
            plus[k] += eps;
            minus[k] -= eps;
            let (ap, am) = (post(plus, [0.0; 3]), post(minus, [0.0; 3]));
            let (up, um) = (
                node_values(&plus, [0.0; 3], 0.0).u,
                node_values(&minus, [0.0; 3], 0.0).u,
            );
            for r in 0..NM {
                jac[(r, k)] = (ap[r] - am[r]) / (2.0 * eps);
            }
            for a in 0..3 {
                u_alpha[(a, k)] = (up[a] - um[a]) / (2.0 * eps);
            }
        }
        let mut jac_f = SMatrix::<f64, Q, 3>::zeros();
        let mut u_f = SMatrix::<f64, 3, 3>::zeros();
        for c in 0..3 {
            let (mut fp, mut fm) = ([0.0; 3], [0.0; 3]);
            fp[c] = eps;
            fm[c] = -eps;
            let (ap, am) = (post(base, fp), post(base, fm));
            let (up, um) = (node_values(&base, fp, 0.0).u, node_values(&base, fm, 0.0).u);
            for r in 0..NM {
                jac_f[(r, c)] = (ap[r] - am[r]) / (2.0 * eps);
            }
            for a in 0..3 {
                u_f[(a, c)] = (up[a] - um[a]) / (2.0 * eps);
            }
        }
        Self {
            m: p * jac * d,
            b: p * jac_f,
            u_of_n: u_alpha * d,
            u_of_f: u_f,
        }
    }

    /// Steady velocity response `G(k)` (3×3) to a force mode `f̂ e^{ik·x}`, `k ≠ 0`.
    fn velocity_response(&self, k: [f64; 3]) -> [[Complex<f64>; 3]; 3] {
        let shift: [Complex<f64>; Q] = std::array::from_fn(|i| {
            Complex::from_polar(
                1.0,
                -(k[0] * C[i][0] as f64 + k[1] * C[i][1] as f64 + k[2] * C[i][2] as f64),
            )
        });
        let a = C18::from_fn(|r, c| {
            let id = if r == c {
                Complex::new(1.0, 0.0)
            } else {
                Complex::new(0.0, 0.0)
            };
            id - shift[r] * self.m[(r, c)]
        });
        let rhs = C18x3::from_fn(|r, c| shift[r] * self.b[(r, c)]);
        let x = a
            .lu()
            .solve(&rhs)
            .expect("the steady problem is regular for k ≠ 0");
        let mut g = [[Complex::new(0.0, 0.0); 3]; 3];
        for a_ in 0..3 {
            for b_ in 0..3 {
                let mut s = Complex::new(self.u_of_f[(a_, b_)], 0.0);
                for i in 0..Q {
                    s += self.u_of_n[(a_, i)] * x[(i, b_)];
                }
                g[a_][b_] = s;
            }
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coupling::mapping::stencil;
    use crate::fluid::{
        FluidKernel, FluidLattice, Forcing, Grid, ReferenceKernel, VectorField, YBoundary,
    };

    /// The Fourier response equals a time-stepped steady state of the reference kernel with a
    /// frozen point force and the compensating uniform force, averaged over two consecutive
    /// steps: the staggered momentum `Σ_x (−1)^{x_a} j_a` at the Nyquist wave number is a
    /// collision invariant that propagation flips each step, so the Nyquist part of a point
    /// force drives an undamped period-2 oscillation about the steady response (whatever the
    /// collision operator; here `j_z = ±f/2` at k = (0, 0, π)).
    #[test]
    fn fourier_response_matches_time_stepping() {
        let n = 8;
        let params = SchemeParams::paper(0.2);
        let fourier = periodic_response(&params, n, [0.0; 3]);
        let grid = Grid::periodic_box([n, n, n]);
        let f0 = 1e-9; // small enough that the advective terms (∝ u²) stay below 1e-9 relative
        let mut force = VectorField::filled(&grid, [0.0; 3]);
        force.comp[2][grid.interior_index(3, 3, 3)] = f0;
        let forcing = Forcing {
            force: Some(&force),
            uniform_force: [0.0, 0.0, -f0 / (n * n * n) as f64],
            mass_source: None,
        };
        let mut lattice = FluidLattice::new(grid.clone(), params, YBoundary::Periodic).unwrap();
        let kernel = ReferenceKernel::new();
        for _ in 0..2000 {
            kernel.step(&mut lattice, &forcing);
        }
        let (_, u_odd) = lattice.current_node_values(&forcing);
        kernel.step(&mut lattice, &forcing);
        let (_, u_even) = lattice.current_node_values(&forcing);
        for r in [[0, 0, 0], [1, 0, 0], [0, 0, 1], [1, -1, 1]] {
            let idx = grid.interior_index(
                (3 + r[0]) as usize,
                (3 + r[1]) as usize,
                (3 + r[2]) as usize,
            );
            let mean = |a: usize| 0.5 * (u_odd.comp[a][idx] + u_even.comp[a][idx]) / f0;
            let predicted = fourier[offset_index(r)][2][2];
            assert!(
                (mean(2) / predicted - 1.0).abs() < 1e-9,
                "{r:?}: {} vs {predicted}",
                mean(2)
            );
            assert!((mean(0) - fourier[offset_index(r)][0][2]).abs() < 1e-9 * predicted.abs());
            // the period-2 part is the Nyquist mode, of amplitude f/2 per Nyquist direction
            let swing = 0.5 * (u_odd.comp[2][idx] - u_even.comp[2][idx]).abs() / f0;
            assert!((swing - 0.5 / (n * n * n) as f64).abs() < 1e-9, "{swing}");
        }
    }

    /// The image part of the response scales like Hasimoto's −2.8373/(6πμL) in Stokes flow.
    #[test]
    fn periodic_images_follow_hasimoto() {
        let params = SchemeParams::paper(0.1);
        let r16 = periodic_response(&params, 16, [0.0; 3])[offset_index([0, 0, 0])][0][0];
        let r32 = periodic_response(&params, 32, [0.0; 3])[offset_index([0, 0, 0])][0][0];
        let predicted = -HASIMOTO / (6.0 * PI_F64 * params.nu) * (1.0 / 16.0 - 1.0 / 32.0);
        assert!(
            ((r16 - r32) / predicted - 1.0).abs() < 0.01,
            "{} vs {predicted}",
            r16 - r32
        );
    }

    #[test]
    fn mobility_on_a_node_is_the_node_response() {
        let params = SchemeParams::paper(0.1);
        let si = SelfInteraction::calibrate(&params, 8, [0.0; 3], 1.0);
        let grid = Grid::periodic_box([8, 8, 8]);
        let m = si.mobility(&stencil(&grid, [2.0, 3.0, 4.0]));
        assert_eq!(m, si.response([0, 0, 0]));
        // isotropic on a node in Stokes flow, symmetric in general
        assert!((m[0][0] - m[2][2]).abs() < 1e-12 * m[0][0]);
        let m = si.mobility(&stencil(&grid, [2.3, 3.6, 4.1]));
        for a in 0..3 {
            for b in 0..3 {
                assert!((m[a][b] - m[b][a]).abs() < 1e-12 * m[0][0]);
            }
        }
    }
}
