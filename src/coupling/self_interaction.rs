//! Correction of the self-induced velocity (issue #3 item 6; not in the paper).
//!
//! A point force distributed with the weights of Eq. (18) disturbs the fluid in the eight
//! nodes around the particle, and the particle then samples that disturbance with the same
//! weights: it partly "sees itself", and settles faster than `V_t` by `f Λ c(ξ)` (validation
//! note Table B; `Λ = d_p/h`, `ξ` the position in the cell). The coefficient depends on the
//! lattice and the collision operator, so it is calibrated here on *this* scheme:
//!
//! * **static part** — the steady linear response of the scheme to a point force, computed
//!   exactly in Fourier space (the one-step map of Appendix A linearised about the fluid at
//!   rest, in a periodic box of the run's size with the compensating uniform force, i.e. the
//!   k = 0 mode removed), gives the node-velocity response `R(r)` at the 27 node offsets
//!   `r ∈ {−1,0,1}³`, and a particle with stencil weights `w_j` sees
//!   `M_s(ξ) = Σ_jk w_j w_k R(x_j − x_k)` per unit force;
//! * **motion** — a particle settling at speed `v` crosses a cell in `h/v` steps while the
//!   near field relaxes in `h²/ν`: at grid Reynolds numbers `v h/ν ≳ 1` the response is not
//!   quasi-static (it lags, and Oseen-screens). The time average over one cell of travel of the
//!   self-velocity of a force moving uniformly along −z is also exact in Fourier space: the
//!   spread of a moving point is a sum of travelling waves `φ_m(k_z) e^{i(k_z − 2πm) v t}`
//!   (the Fourier series of the hat function over the cell), each answered by the scheme's
//!   periodic response at its frequency, `G(k, ω) = U(e^{iω} − S M)⁻¹ S B + W e^{−iω}` (the
//!   particle samples the node velocity with the half force of the previous step). The column
//!   average `M_d(s_x, s_y)` minus the static column average, tabulated over the horizontal
//!   position in the cell, is added to `M_s`;
//! * the periodic images are physics (Hasimoto), not error, so their Stokes part
//!   `−2.8373/(6πμL)` is added back;
//! * a particle that gave the fluid the force `F` last step sees its own disturbance
//!   `u_self = M F` and its own volume `φ_self = V_p Σ_j w_j²`; both are subtracted from what it
//!   samples.
//!
//! Exact for a single particle settling steadily along −z at the calibration speed; for a
//! suspension it removes the mean self-interaction of particles moving near that speed.

use super::mapping::{self_overlap, Stencil};
use crate::fluid::collision::{collide, node_values, SchemeParams};
use crate::lattice::moments::{
    moments_to_populations, populations_to_moments, J, NM, PI, PI_PAIRS,
};
use crate::lattice::{C, Q};
use crate::particles::lanes::{Lanes, Mask, Real, WIDTH};
use crate::particles::motion::FluidSample;
use nalgebra::{Complex, SMatrix};
use rayon::prelude::*;
use std::f64::consts::PI as PI_F64;

/// Hasimoto's (1959) self-image coefficient of a simple cubic array: the image velocity at a
/// point force in a periodic box of side L is `−2.8373 F/(6πμL)` (validation note Table B).
pub const HASIMOTO: f64 = 2.8373;

type C18 = SMatrix<Complex<f64>, Q, Q>;
type C18x3 = SMatrix<Complex<f64>, Q, 3>;

/// Points per axis of the table of the motion correction over `(s_x, s_y) ∈ [0, 1]²`.
pub const COLUMN_TABLE: usize = 9;
/// Aliases `|m| ≤ M_ALIAS` of the hat function's Fourier series kept (|φ_m|² falls as m⁻⁴).
pub const M_ALIAS: i32 = 4;

/// The calibrated self-interaction of a point particle on this lattice.
#[derive(Clone, Debug, PartialEq)]
pub struct SelfInteraction {
    /// `R_loc(r)` for `r = (dx, dy, dz) ∈ {−1,0,1}³`, index `(dz+1)·9 + (dy+1)·3 + (dx+1)`;
    /// `R[r][a][b]` = velocity component a per unit force component b.
    response: Vec<[[f64; 3]; 3]>,
    /// `R_loc` summed over the offsets of each pattern of `|r|`: entry `4|dz| + 2|dy| + |dx|`
    /// holds `Σ R_loc(r)` over the `2^(|dx|+|dy|+|dz|)` offsets with those magnitudes (see
    /// [`Self::static_mobility`]).
    by_magnitude: [[[f64; 3]; 3]; 8],
    /// Motion correction of the column average, on the `COLUMN_TABLE²` grid of `(s_x, s_y)`
    /// (`s_x` fastest); each row padded with a zero, so that a row is one 4-wide operation.
    motion: Vec<[Row; 3]>,
}

/// A row of a 3×3 matrix padded with a zero: the layout of the motion table's entries, which
/// [`TableReal::bilinear`] reads (one 4-wide product and sum per row).
pub type Row = [f64; 4];

impl SelfInteraction {
    /// Calibrates on a periodic box of `n` nodes per side for the scheme `params`, for a
    /// particle settling along −z at `settling_speed` (0 for the static response only).
    pub fn calibrate(params: &SchemeParams, n: usize, settling_speed: f64, rho_l: f64) -> Self {
        let cal = calibration_sums(params, n, settling_speed);
        let image = HASIMOTO / (6.0 * PI_F64 * rho_l * params.nu * n as f64);
        let mut response = cal.response;
        for r in &mut response {
            for a in 0..3 {
                r[a][a] += image;
            }
        }
        let mut by_magnitude = [[[0.0; 3]; 3]; 8];
        for (i, r) in response.iter().enumerate() {
            // offset components from the index of `response`: dz, then dy, then dx
            let d = [i % 3, (i / 3) % 3, i / 9].map(|c| c as i32 - 1);
            let group = &mut by_magnitude[magnitude_index(d)];
            for a in 0..3 {
                for b in 0..3 {
                    group[a][b] += r[a][b];
                }
            }
        }
        Self {
            response,
            by_magnitude,
            motion: cal
                .motion
                .iter()
                .map(|m| m.map(|r| [r[0], r[1], r[2], 0.0]))
                .collect(),
        }
    }

    /// The motion correction at horizontal cell position `(s_x, s_y)` (bilinear in the table).
    #[inline(always)]
    pub fn motion_correction(&self, s: [f64; 2]) -> [[f64; 3]; 3] {
        self.motion_correction_at(s)
    }

    /// [`Self::motion_correction`] for one particle (`f64`) or a batch in lanes, the same
    /// operations lane by lane (issue #16: the weights in lanes, the table per lane).
    #[inline(always)]
    pub fn motion_correction_at<R: TableReal>(&self, s: [R; 2]) -> [[R; 3]; 3] {
        // (no closures in the lanes' path: the compiler may keep one out of line, compiled
        // without the SIMD variant's instruction set)
        let (i0, f) = (table_position(s[0]), table_position(s[1]));
        let (i0, f) = ([i0.0, f.0], [i0.1, f.1]);
        let one = R::splat(1.0);
        let w = [
            (one - f[0]) * (one - f[1]),
            f[0] * (one - f[1]),
            (one - f[0]) * f[1],
            f[0] * f[1],
        ];
        R::bilinear(&self.motion, i0, w)
    }

    /// The response at node offset `r` (each component in −1..=1).
    pub fn response(&self, r: [i32; 3]) -> [[f64; 3]; 3] {
        self.response[offset_index(r)]
    }

    /// The self-mobility of a particle at `x` with stencil `st`: the static
    /// `Σ_jk w_j w_k R_loc(x_j − x_k)` plus the motion correction of its column.
    pub fn mobility(&self, st: &Stencil, x: [f64; 3]) -> [[f64; 3]; 3] {
        self.mobility_at(&st.w, [x[0], x[1]])
    }

    /// [`Self::mobility`] from the stencil weights `w` and the horizontal position `s`, for
    /// one particle or a batch in lanes.
    #[inline(always)]
    fn mobility_at<R: TableReal>(&self, w: &[R; 8], s: [R; 2]) -> [[R; 3]; 3] {
        let mut m = self.static_mobility_at(w);
        let d = self.motion_correction_at(s);
        for a in 0..3 {
            for b in 0..3 {
                m[a][b] = m[a][b] + d[a][b];
            }
        }
        m
    }

    /// The static self-mobility at a stencil, `Σ_jk w_j w_k R_loc(x_j − x_k)`.
    ///
    /// The trilinear weights factor over the axes, `w_j = Π_a f_a(d_ja)` with `f_a(0) = 1 − s_a`,
    /// `f_a(1) = s_a`, so the 64 pairs' weight at offset `r = d_j − d_k` is `Π_a c_a(r_a)` with
    /// `c_a(0) = f_a(0)² + f_a(1)²` and `c_a(±1) = f_a(0) f_a(1)`. That weight depends on the
    /// offset only through `|r_a|`, so the sum is one over the 8 patterns of `|r|` with the
    /// responses of each pattern's offsets summed once at calibration (`by_magnitude`): 8
    /// terms per particle instead of 27 (issue #16: the 27-term sum was 40% of a corrected
    /// step's instructions) or the 64 pairs (equal to the pair sum to round-off,
    /// `factored_mobility_equals_the_pair_sum`). The axis factors are the stencil's marginal
    /// weights (the sums of `w` over the corners with `d_a = 0` and with `d_a = 1`).
    pub fn static_mobility(&self, st: &Stencil) -> [[f64; 3]; 3] {
        self.static_mobility_at(&st.w)
    }

    /// [`Self::static_mobility`] from the stencil weights, for one particle or a batch in lanes.
    #[inline(always)]
    fn static_mobility_at<R: Real>(&self, w: &[R; 8]) -> [[R; 3]; 3] {
        let c = [marginal(w, 0), marginal(w, 1), marginal(w, 2)];
        let mut m = [[R::splat(0.0); 3]; 3];
        for (p, group) in self.by_magnitude.iter().enumerate() {
            let weight = c[2][p >> 2] * c[1][(p >> 1) & 1] * c[0][p & 1];
            add_scaled_entries(&mut m, weight, group);
        }
        m
    }

    /// Removes a particle's own disturbance from its sample: `given` is the force it gave the
    /// fluid in the last step, `volume` its volume `V_p` (in units of `V_l = h³`). With the
    /// volume-fraction terms the fluid received that force divided by the sampled φ_l
    /// (Sec. II.A, `f = −F_p/(φ_l V_l)`), so the disturbance to remove is that of `given/φ_l`.
    pub fn correct(
        &self,
        st: &Stencil,
        x: [f64; 3],
        given: [f64; 3],
        volume_fraction_terms: bool,
        volume: f64,
        sample: &mut FluidSample,
    ) {
        let own = Own {
            w: &st.w,
            s: [x[0], x[1]],
            given,
        };
        self.correct_at(own, volume_fraction_terms, volume, sample);
    }

    /// [`Self::correct`] for one particle or a batch in lanes (the fast path's chunks), the
    /// same operations lane by lane: each particle gets the bits of its own correction.
    #[inline(always)]
    pub fn correct_at<R: TableReal>(
        &self,
        own: Own<R>,
        volume_fraction_terms: bool,
        volume: f64,
        sample: &mut FluidSample<R>,
    ) {
        let liquid = if volume_fraction_terms {
            R::splat(1.0) - sample.phi
        } else {
            R::splat(1.0)
        };
        let g = own.given;
        let own_force = [g[0] / liquid, g[1] / liquid, g[2] / liquid];
        let m = self.mobility_at(own.w, own.s);
        for a in 0..3 {
            // summed in order (as `Iterator::sum`: its −0 start leaves the first term's bits)
            let du = m[a][0] * own_force[0] + m[a][1] * own_force[1] + m[a][2] * own_force[2];
            sample.u[a] = sample.u[a] - du;
        }
        sample.phi = sample.phi - self_overlap(own.w) * volume;
    }
}

/// What a particle's self-interaction correction needs of it: its stencil weights `w`, its
/// horizontal position `s = (x, y)`, and the force `given` it gave the fluid in the last step
/// (one particle, or a batch in lanes).
#[derive(Clone, Copy, Debug)]
pub struct Own<'a, R> {
    /// The stencil weights of Eq. (18).
    pub w: &'a [R; 8],
    /// The horizontal position `(x, y)`.
    pub s: [R; 2],
    /// The force given to the fluid in the last step.
    pub given: [R; 3],
}

/// What the motion correction needs beyond arithmetic, for one particle (`f64`) or a batch
/// ([`Lanes`]): the fraction of a coordinate in its cell, the integer part, and the bilinear
/// sum over a cell of the table, whose entries differ from lane to lane.
pub trait TableReal: Real {
    /// `v.rem_euclid(1.0)` with the same bits (`cell_fraction`).
    fn cell_fraction(self) -> Self;
    /// The integer part, `v.trunc()` (for `v ≥ 0` what a truncation to an integer gives).
    fn trunc(self) -> Self;
    /// `Σ_c w_c · table[(i + di_c) + COLUMN_TABLE·(j + dj_c)]` over the corners `(di, dj)` =
    /// (0, 0), (1, 0), (0, 1), (1, 1) of the table cell at the integer values `cell = (i, j)`,
    /// in that order from zero, per lane (panics for a cell outside the table).
    fn bilinear(table: &[[Row; 3]], cell: [Self; 2], w: [Self; 4]) -> [[Self; 3]; 3];
}

impl TableReal for f64 {
    #[inline(always)]
    fn cell_fraction(self) -> f64 {
        cell_fraction(self)
    }
    #[inline(always)]
    fn trunc(self) -> f64 {
        f64::trunc(self)
    }
    #[inline(always)]
    fn bilinear(table: &[[Row; 3]], cell: [f64; 2], w: [f64; 4]) -> [[f64; 3]; 3] {
        // the index formed exactly in f64 (small integers), one conversion
        let base = (cell[1] * COLUMN_TABLE as f64 + cell[0]) as usize;
        let corners = &table[base..base + COLUMN_TABLE + 2];
        let mut m = [[0.0; 4]; 3];
        for (c, w) in [0, 1, COLUMN_TABLE, COLUMN_TABLE + 1].into_iter().zip(w) {
            for (row, t) in m.iter_mut().zip(&corners[c]) {
                // `m += w·c` a row at a time (written 4-wide; the compiler emits nine scalar
                // products and sums per corner instead, the rows' fourth entries being unread:
                // 72 instructions per particle in the lanes' path, callgrind, 24th session —
                // explicit 4-wide vectors, the same unfused operations, would take 24)
                for (x, &y) in row.iter_mut().zip(t) {
                    *x += w * y;
                }
            }
        }
        [
            [m[0][0], m[0][1], m[0][2]],
            [m[1][0], m[1][1], m[1][2]],
            [m[2][0], m[2][1], m[2][2]],
        ]
    }
}

impl TableReal for Lanes {
    #[inline(always)]
    fn cell_fraction(self) -> Lanes {
        // every lane in the exact range (the usual case): whole-register operations
        let inside = Lanes::splat(0.0).cmp_le(self) & self.cmp_lt(Lanes::splat(9.0e15));
        if inside.all() {
            self - self.trunc()
        } else {
            let mut out = self;
            for v in &mut out.0 {
                *v = cell_fraction(*v);
            }
            out
        }
    }
    #[inline(always)]
    fn trunc(self) -> Lanes {
        let mut out = self;
        for v in &mut out.0 {
            *v = v.trunc();
        }
        out
    }
    /// Lane by lane the one particle's sum (its four corners are its own), then transposed:
    /// nine values per particle moved into lanes instead of the 36 entries.
    #[inline(always)]
    fn bilinear(table: &[[Row; 3]], cell: [Lanes; 2], w: [Lanes; 4]) -> [[Lanes; 3]; 3] {
        let mut out = [[Lanes::default(); 3]; 3];
        for l in 0..WIDTH {
            let cell = [cell[0].0[l], cell[1].0[l]];
            let m = f64::bilinear(table, cell, [w[0].0[l], w[1].0[l], w[2].0[l], w[3].0[l]]);
            for a in 0..3 {
                for b in 0..3 {
                    out[a][b].0[l] = m[a][b];
                }
            }
        }
        out
    }
}

/// The table cell and the fraction within it, `(i0, f)`, along one axis at coordinate `v`:
/// the cell fraction scaled to the table, `pos`, its integer part (as a truncation to an
/// integer, `pos` ≥ 0) capped at the last cell, and `pos − i0`.
#[inline(always)]
fn table_position<R: TableReal>(v: R) -> (R, R) {
    let t = (COLUMN_TABLE - 1) as f64;
    let pos = (v.cell_fraction() * t).min(R::splat(t));
    let i0 = pos.trunc().min(R::splat((COLUMN_TABLE - 2) as f64));
    (i0, pos - i0)
}

/// `[c(0), c(±1)]` of axis `a`: from the stencil's marginal weights `near`, `far` (each side's
/// four corner weights summed in corner order, as `Iterator::sum`, whose −0 start leaves the
/// first term's bits), `[near² + far², near·far]`.
#[inline(always)]
fn marginal<R: Real>(w: &[R; 8], a: usize) -> [R; 2] {
    let (f, n) = (SIDES[a][1], SIDES[a][0]);
    let far = w[f[0]] + w[f[1]] + w[f[2]] + w[f[3]];
    let near = w[n[0]] + w[n[1]] + w[n[2]] + w[n[3]];
    [near * near + far * far, near * far]
}

/// `SIDES[a][d]`: the four stencil corners on side `d_a = d` of axis `a`, in increasing order
/// (constants: the corner indices known to the compiler).
const SIDES: [[[usize; 4]; 2]; 3] = [
    [side(1, false), side(1, true)],
    [side(2, false), side(2, true)],
    [side(4, false), side(4, true)],
];

/// The four stencil corners, in increasing order, on the far (`d_a = 1`) or the near side of
/// the axis whose corner bit is `bit`.
const fn side(bit: usize, far: bool) -> [usize; 4] {
    let mut out = [0; 4];
    let (mut n, mut k) = (0, 0);
    while k < 8 {
        if (k & bit != 0) == far {
            out[n] = k;
            n += 1;
        }
        k += 1;
    }
    out
}

/// `v.rem_euclid(1.0)`, the fraction of a coordinate within its cell, with the same bits: for
/// `0 ≤ v < 2^53` (positions lie in `[0, L)`) `v − trunc(v)` is exact, without the library's
/// `fmod` call per component (with `floor`, ~15% of a corrected step; issue #16).
#[inline(always)]
fn cell_fraction(v: f64) -> f64 {
    if (0.0..9.0e15).contains(&v) {
        v - (v as i64) as f64
    } else {
        v.rem_euclid(1.0)
    }
}

/// `m += w·c`, entry by entry (`c` constant, `w` per lane).
#[inline(always)]
fn add_scaled_entries<R: Real>(m: &mut [[R; 3]; 3], w: R, c: &[[f64; 3]; 3]) {
    for a in 0..3 {
        for b in 0..3 {
            m[a][b] = m[a][b] + w * c[a][b];
        }
    }
}

/// The index in `by_magnitude` of offset `r`'s pattern of magnitudes, `4|dz| + 2|dy| + |dx|`.
fn magnitude_index(r: [i32; 3]) -> usize {
    (4 * r[2].unsigned_abs() + 2 * r[1].unsigned_abs() + r[0].unsigned_abs()) as usize
}

/// The offset of stencil corner `k` from the base corner (the explicit pair sum's, in tests).
#[cfg(test)]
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

/// `φ_m(k) = ∫₀¹ Φ(k, s) e^{−2πims} ds` with `Φ(k, s) = e^{iks}[(1 − s) + s e^{−ik}]`: the
/// Fourier coefficients over the cell of the 1D hat spread of a point at `z = n + s`
/// (`Σ_j hat(j − z) e^{−ikj} = e^{−ikz} Φ(k, s)`, periodic in s).
pub fn hat_alias(k: f64, m: i32) -> Complex<f64> {
    let a = k - 2.0 * PI_F64 * m as f64;
    let e = Complex::from_polar(1.0, k);
    let i = Complex::new(0.0, 1.0);
    let (j0, j1) = if a.abs() < 1e-12 {
        (Complex::new(1.0, 0.0), Complex::new(0.5, 0.0))
    } else {
        let ia = i * a;
        ((e - 1.0) / ia, e / ia + (e - 1.0) / (a * a))
    };
    j0 + j1 * (Complex::from_polar(1.0, -k) - 1.0)
}

/// `|Σ_j hat(j − x) e^{−ikj}|² = |(1 − s) + s e^{−ik}|²` for a fixed coordinate with fraction s.
fn hat_power(k: f64, s: f64) -> f64 {
    (Complex::new(1.0 - s, 0.0) + Complex::from_polar(s, -k)).norm_sqr()
}

/// The exact steady node-velocity response of the periodic lattice (`n³`, compensating force,
/// no image subtraction) to a unit point force at a node, at the 27 offsets.
pub fn periodic_response(params: &SchemeParams, n: usize) -> Vec<[[f64; 3]; 3]> {
    calibration_sums(params, n, 0.0).response
}

/// The velocity variance that independent, uniformly placed point forces induce at one another
/// on this lattice (a periodic `n³` box, compensating force, trilinear spreading and sampling):
/// per unit force along z and per pair, `(1/n⁶) Σ_{k≠0} |G_az(k)|² P(k)²` for `a = x, y, z`,
/// with `P(k) = Π_d (2/3 + cos k_d/3)` the position average of `|Σ_j w_j e^{ik·x_j}|²`. This
/// is the Caflisch–Luke lattice sum of the discretised problem (validation note D7 gives its
/// continuum value); multiply by the number of pairs per particle and by `F²`.
pub fn pair_velocity_variance(params: &SchemeParams, n: usize) -> [f64; 3] {
    let lin = Linearisation::new(params, [0.0; 3]);
    let nf = n as f64;
    let per_plane: Vec<[f64; 3]> = (0..n)
        .into_par_iter()
        .map(|kz| {
            let mut acc = [0.0; 3];
            for ky in 0..n {
                for kx in 0..n {
                    if kx == 0 && ky == 0 && kz == 0 {
                        continue;
                    }
                    let k = [kx, ky, kz].map(|m| 2.0 * PI_F64 * m as f64 / nf);
                    let g = lin.velocity_response(k, 0.0);
                    let p: f64 = k.iter().map(|kd| 2.0 / 3.0 + kd.cos() / 3.0).product();
                    for a in 0..3 {
                        acc[a] += g[a][2].norm_sqr() * p * p;
                    }
                }
            }
            acc
        })
        .collect();
    let mut total = [0.0; 3];
    for plane in per_plane {
        for a in 0..3 {
            total[a] += plane[a];
        }
    }
    total.map(|v| v / nf.powi(6))
}

/// Results of the Fourier sums of the calibration.
struct CalibrationSums {
    response: Vec<[[f64; 3]; 3]>,
    motion: Vec<[[f64; 3]; 3]>,
}

fn add_scaled(acc: &mut [[f64; 3]; 3], g: &[[Complex<f64>; 3]; 3], w: f64) {
    for a in 0..3 {
        for b in 0..3 {
            acc[a][b] += w * g[a][b].re;
        }
    }
}

/// The static response at 27 offsets and the motion correction table (see the module docs).
fn calibration_sums(params: &SchemeParams, n: usize, speed: f64) -> CalibrationSums {
    let lin = Linearisation::new(params, [0.0; 3]);
    let nf = n as f64;
    let t = COLUMN_TABLE;
    let s_of = |i: usize| i as f64 / (t - 1) as f64;
    let per_plane: Vec<CalibrationSums> = (0..n)
        .into_par_iter()
        .map(|kz| {
            let mut response = vec![[[0.0; 3]; 3]; 27];
            let mut motion = vec![[[0.0; 3]; 3]; t * t];
            for ky in 0..n {
                for kx in 0..n {
                    if kx == 0 && ky == 0 && kz == 0 {
                        continue; // removed by the compensating uniform force
                    }
                    let k = [kx, ky, kz].map(|m| 2.0 * PI_F64 * m as f64 / nf);
                    let g = lin.velocity_response(k, 0.0);
                    for (o, out) in response.iter_mut().enumerate() {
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
                    if speed == 0.0 {
                        continue;
                    }
                    // moving minus static column averages, alias by alias
                    let mut diff = [[Complex::new(0.0, 0.0); 3]; 3];
                    for m in -M_ALIAS..=M_ALIAS {
                        let w = hat_alias(k[2], m).norm_sqr();
                        if w < 1e-300 {
                            continue;
                        }
                        let omega = (k[2] - 2.0 * PI_F64 * m as f64) * speed;
                        let gm = lin.velocity_response(k, omega);
                        for a in 0..3 {
                            for b in 0..3 {
                                diff[a][b] += (gm[a][b] - g[a][b]) * w;
                            }
                        }
                    }
                    for j in 0..t {
                        let py = hat_power(k[1], s_of(j));
                        for i in 0..t {
                            add_scaled(
                                &mut motion[j * t + i],
                                &diff,
                                hat_power(k[0], s_of(i)) * py,
                            );
                        }
                    }
                }
            }
            CalibrationSums { response, motion }
        })
        .collect();
    let norm = 1.0 / (nf * nf * nf);
    let mut total = CalibrationSums {
        response: vec![[[0.0; 3]; 3]; 27],
        motion: vec![[[0.0; 3]; 3]; t * t],
    };
    for plane in per_plane {
        for (acc, p) in total
            .response
            .iter_mut()
            .zip(&plane.response)
            .chain(total.motion.iter_mut().zip(&plane.motion))
        {
            for a in 0..3 {
                for b in 0..3 {
                    acc[a][b] += p[a][b];
                }
            }
        }
    }
    for r in total.response.iter_mut().chain(total.motion.iter_mut()) {
        *r = r.map(|row| row.map(|v| v * norm));
    }
    total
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

    /// Periodic velocity response `G(k, ω)` (3×3) to a force `f̂ e^{i(k·x + ωn)}` (ω = 0: the
    /// steady response), as sampled by a particle: the node velocity with the previous step's
    /// half force, `U X + W e^{−iω}` with `X = (e^{iω} − S M)⁻¹ S B`.
    fn velocity_response(&self, k: [f64; 3], omega: f64) -> [[Complex<f64>; 3]; 3] {
        let rot = Complex::from_polar(1.0, omega);
        let shift: [Complex<f64>; Q] = std::array::from_fn(|i| {
            Complex::from_polar(
                1.0,
                -(k[0] * C[i][0] as f64 + k[1] * C[i][1] as f64 + k[2] * C[i][2] as f64),
            )
        });
        let a = C18::from_fn(|r, c| {
            let id = if r == c { rot } else { Complex::new(0.0, 0.0) };
            id - shift[r] * self.m[(r, c)]
        });
        let rhs = C18x3::from_fn(|r, c| shift[r] * self.b[(r, c)]);
        let x = a
            .lu()
            .solve(&rhs)
            .expect("the periodic problem is regular for k ≠ 0");
        let lag = Complex::from_polar(1.0, -omega);
        let mut g = [[Complex::new(0.0, 0.0); 3]; 3];
        for a_ in 0..3 {
            for b_ in 0..3 {
                let mut s = lag * self.u_of_f[(a_, b_)];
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
        let fourier = periodic_response(&params, n);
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

    /// The column-averaged self-velocity of a force moving uniformly along −z equals the
    /// static column average plus the motion correction (images included on both sides).
    #[test]
    fn moving_force_matches_time_stepping() {
        let n = 10;
        let (nu, v) = (3e-3, 0.0125); // grid Reynolds number v h/ν ≈ 4
        let params = SchemeParams::paper(nu);
        let si = SelfInteraction::calibrate(&params, n, v, 1.0);
        let image = HASIMOTO / (6.0 * PI_F64 * nu * n as f64);
        let grid = Grid::periodic_box([n, n, n]);
        let pairs = grid.periodic_halo_pairs();
        let f0 = 1e-9;
        let x0 = [4.5, 4.25, 9.7];
        let kernel = ReferenceKernel::new();
        let mut lattice = FluidLattice::new(grid.clone(), params, YBoundary::Periodic).unwrap();
        let mut force = VectorField::filled(&grid, [0.0; 3]);
        let mut previous = VectorField::filled(&grid, [0.0; 3]);
        let (mut sum, mut count, mut static_col) = (0.0, 0usize, 0.0);
        // ten e-foldings of the box mode (844 steps each) before averaging over ten cells
        let (settle, cells) = (100.0, 10.0);
        let total = ((cells + settle) / v) as usize;
        for step in 0..total {
            let x = [x0[0], x0[1], (x0[2] - v * step as f64).rem_euclid(n as f64)];
            let st = stencil(&grid, x);
            // the particle samples u* = (j⁻ + f_{n−1}/2)/ρ⁻
            let lagged = Forcing {
                force: Some(&previous),
                uniform_force: [0.0, 0.0, -f0 / (n * n * n) as f64],
                mass_source: None,
            };
            let (_, mut u) = lattice.current_node_values(&lagged);
            for c in &mut u.comp {
                crate::coupling::mapping::fill_halo(c, &pairs);
            }
            if step as f64 >= settle / v {
                sum += st.interpolate_vector(&u)[2] / f0;
                count += 1;
                let m = si.static_mobility(&st)[2][2] - image;
                static_col += m;
            }
            for c in &mut force.comp {
                c.fill(0.0);
            }
            st.spread_vector(&mut force, [0.0, 0.0, f0]);
            for c in &mut force.comp {
                crate::coupling::mapping::fold_halo(c, &pairs);
            }
            let forcing = Forcing {
                force: Some(&force),
                uniform_force: [0.0, 0.0, -f0 / (n * n * n) as f64],
                mass_source: None,
            };
            kernel.step(&mut lattice, &forcing);
            previous.clone_from(&force);
        }
        let measured = sum / count as f64;
        let predicted = static_col / count as f64 + si.motion_correction([x0[0], x0[1]])[2][2];
        assert!(
            (measured / predicted - 1.0).abs() < 1e-4,
            "measured {measured}, predicted {predicted}, static column {}",
            static_col / count as f64
        );
    }

    /// The hat's aliases satisfy Parseval: Σ_m |φ_m|² = ∫|Φ|² = 2/3 + cos(k)/3.
    #[test]
    fn hat_aliases_satisfy_parseval() {
        for k in [0.0, 0.3, 1.7, PI_F64] {
            let sum: f64 = (-200..=200).map(|m| hat_alias(k, m).norm_sqr()).sum();
            assert!(
                (sum - (2.0 / 3.0 + k.cos() / 3.0)).abs() < 1e-8,
                "{k}: {sum}"
            );
        }
        assert!((hat_alias(0.0, 0).re - 1.0).abs() < 1e-15);
        assert!(hat_alias(0.0, 3).norm() < 1e-15);
    }

    /// The image part of the response scales like Hasimoto's −2.8373/(6πμL) in Stokes flow.
    #[test]
    fn periodic_images_follow_hasimoto() {
        let params = SchemeParams::paper(0.1);
        let r16 = periodic_response(&params, 16)[offset_index([0, 0, 0])][0][0];
        let r32 = periodic_response(&params, 32)[offset_index([0, 0, 0])][0][0];
        let predicted = -HASIMOTO / (6.0 * PI_F64 * params.nu) * (1.0 / 16.0 - 1.0 / 32.0);
        assert!(
            ((r16 - r32) / predicted - 1.0).abs() < 0.01,
            "{} vs {predicted}",
            r16 - r32
        );
    }

    /// The cell fraction has `rem_euclid(1)`'s bits: integers, −0.0, fractions next to 1,
    /// large and negative coordinates, and a sweep of positions in a box.
    #[test]
    fn cell_fraction_is_rem_euclid_bit_for_bit() {
        let mut values = vec![
            0.0,
            -0.0,
            1.0,
            7.0,
            0.999_999_999_999_999_9,
            1.0 - f64::EPSILON,
            49.999_999_999_999_99,
            1e15 + 0.5,
            -0.25,
            -3.75,
            f64::MIN_POSITIVE,
        ];
        values.extend((0..20_000).map(|k| k as f64 * 0.002_503_7));
        for v in values {
            assert_eq!(
                cell_fraction(v).to_bits(),
                v.rem_euclid(1.0).to_bits(),
                "{v}"
            );
        }
        assert!(cell_fraction(f64::NAN).is_nan());
    }

    /// The factored sum over the 27 offsets equals the explicit sum over the 64 corner pairs
    /// `Σ_jk w_j w_k R(d_j − d_k)` to round-off, on and off nodes and next to cell edges.
    #[test]
    fn factored_mobility_equals_the_pair_sum() {
        let params = SchemeParams::paper(0.1);
        let si = SelfInteraction::calibrate(&params, 8, 0.0, 1.0);
        let grid = Grid::periodic_box([8, 8, 8]);
        let pair_sum = |st: &Stencil| {
            let mut m = [[0.0; 3]; 3];
            for j in 0..8 {
                for k in 0..8 {
                    let (dj, dk) = (corner(j), corner(k));
                    let r = si.response([dj[0] - dk[0], dj[1] - dk[1], dj[2] - dk[2]]);
                    for a in 0..3 {
                        for b in 0..3 {
                            m[a][b] += st.w[j] * st.w[k] * r[a][b];
                        }
                    }
                }
            }
            m
        };
        let scale = si.response([0, 0, 0])[0][0];
        for x in [
            [2.0, 3.0, 4.0],
            [2.3, 3.6, 4.1],
            [0.5, 0.5, 0.5],
            [7.999_999, 0.000_001, 3.25],
            [1.9, 5.1, 6.73],
        ] {
            let st = stencil(&grid, x);
            let (f, p) = (si.static_mobility(&st), pair_sum(&st));
            for a in 0..3 {
                for b in 0..3 {
                    assert!(
                        (f[a][b] - p[a][b]).abs() < 1e-14 * scale,
                        "x = {x:?}, [{a}][{b}]: {} vs {}",
                        f[a][b],
                        p[a][b]
                    );
                }
            }
        }
    }

    #[test]
    fn mobility_on_a_node_is_the_node_response() {
        let params = SchemeParams::paper(0.1);
        let si = SelfInteraction::calibrate(&params, 8, 0.0, 1.0);
        let grid = Grid::periodic_box([8, 8, 8]);
        let x = [2.0, 3.0, 4.0];
        let m = si.mobility(&stencil(&grid, x), x);
        assert_eq!(m, si.response([0, 0, 0]));
        // isotropic on a node in Stokes flow, symmetric in general
        assert!((m[0][0] - m[2][2]).abs() < 1e-12 * m[0][0]);
        let x = [2.3, 3.6, 4.1];
        let m = si.mobility(&stencil(&grid, x), x);
        for a in 0..3 {
            for b in 0..3 {
                assert!((m[a][b] - m[b][a]).abs() < 1e-12 * m[0][0]);
            }
        }
    }

    /// The correction in lanes (the fast path's batches) gives each particle the bits of its
    /// own correction (the reference path's), with and without the volume-fraction terms and
    /// with a motion table that is not zero; the lanes' cell fraction gives the scalar one's
    /// bits inside its exact range and, lane by lane, outside it.
    #[test]
    fn a_batch_is_corrected_as_its_particles_bit_for_bit() {
        let n = 8;
        let params = SchemeParams::paper(3e-3);
        let si = SelfInteraction::calibrate(&params, n, 0.0125, 1.0);
        assert!(si.motion_correction([0.3, 0.6])[2][2] != 0.0);
        let grid = Grid::periodic_box([n, n, n]);
        let xs = [
            [2.0, 3.0, 4.0],
            [2.3, 3.6, 4.1],
            [0.5, 0.5, 0.5],
            [7.999_999, 0.000_001, 3.25],
            [1.9, 5.1, 6.73],
            [0.0, 7.5, 0.25],
            [4.75, 4.125, 2.0],
            [6.01, 1.99, 5.5],
        ];
        let given = |p: usize| [1e-3 * (p as f64 + 1.0), -2e-4, 5e-3 - p as f64 * 1e-3];
        let sample = |p: usize| {
            let t = p as f64;
            FluidSample {
                u: [0.01 * t, -0.002, 0.003 + 1e-4 * t],
                omega: [1e-4, 2e-4 * t, -3e-4],
                accel: [0.0, 1e-6 * t, 0.0],
                phi: 0.01 + 0.003 * t,
            }
        };
        let lanes = |f: &dyn Fn(usize) -> f64| Lanes(std::array::from_fn(f));
        for vf in [false, true] {
            for (b, batch) in xs.chunks(WIDTH).enumerate() {
                let p = |l: usize| b * WIDTH + l;
                let st: Vec<Stencil> = batch.iter().map(|&x| stencil(&grid, x)).collect();
                let w: [Lanes; 8] = std::array::from_fn(|k| lanes(&|l| st[l].w[k]));
                let mut together = FluidSample {
                    u: std::array::from_fn(|a| lanes(&|l| sample(p(l)).u[a])),
                    omega: std::array::from_fn(|a| lanes(&|l| sample(p(l)).omega[a])),
                    accel: std::array::from_fn(|a| lanes(&|l| sample(p(l)).accel[a])),
                    phi: lanes(&|l| sample(p(l)).phi),
                };
                let own = Own {
                    w: &w,
                    s: [lanes(&|l| batch[l][0]), lanes(&|l| batch[l][1])],
                    given: std::array::from_fn(|a| lanes(&|l| given(p(l))[a])),
                };
                si.correct_at(own, vf, 0.05, &mut together);
                for (l, x) in batch.iter().enumerate() {
                    let mut alone = sample(p(l));
                    si.correct(&st[l], *x, given(p(l)), vf, 0.05, &mut alone);
                    for a in 0..3 {
                        assert_eq!(together.u[a].0[l].to_bits(), alone.u[a].to_bits());
                        assert_eq!(together.omega[a].0[l], alone.omega[a]);
                    }
                    assert_eq!(together.phi.0[l].to_bits(), alone.phi.to_bits());
                    assert!(alone.u != sample(p(l)).u && alone.phi < sample(p(l)).phi);
                }
            }
        }
        for v in [
            [0.0, 0.5, 7.999, 1e15, 2.25, -3.0, 0.999_999, 6.5],
            [-0.25, 3.5, 1e16, f64::NAN, -1e15, 1e-300, 4.0, -0.0],
        ] {
            let f = TableReal::cell_fraction(Lanes(v));
            for l in 0..WIDTH {
                assert_eq!(f.0[l].to_bits(), cell_fraction(v[l]).to_bits(), "{}", v[l]);
                assert_eq!(Lanes(v).trunc().0[l].to_bits(), v[l].trunc().to_bits());
            }
        }
    }
}
