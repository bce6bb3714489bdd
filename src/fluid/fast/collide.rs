//! The collision of the fast kernel for a chunk of `W` nodes: steps 1–6 of the scheme (scheme
//! note §4) with the moment transforms factored over opposite pairs (see the documentation of
//! [`super`]), and the per-chunk inputs it reads.

use crate::fluid::collision::{SchemeParams, RHO0};
use crate::fluid::forcing::Forcing;
use crate::lattice::Q;

/// Per-step constants of the collision.
#[derive(Clone, Copy, Debug)]
pub(super) struct Coeffs {
    stress: f64,
    g3: f64,
    g4: f64,
}

impl Coeffs {
    pub(super) fn new(p: &SchemeParams) -> Self {
        Self {
            stress: p.stress_factor(),
            g3: p.third_order_ghost,
            g4: p.fourth_order_ghost,
        }
    }
}

/// `W` consecutive values of `src` from `at` (an explicit lane loop: a slice copy of a
/// run-time length would become a call to `memcpy`).
#[inline(always)]
#[allow(clippy::manual_memcpy)]
fn load<const W: usize>(src: &[f64], at: usize) -> [f64; W] {
    let s = &src[at..at + W];
    let mut v = [0.0; W];
    for l in 0..W {
        v[l] = s[l];
    }
    v
}

/// The forcing of one chunk: force density per component and mass source.
pub(super) struct ChunkForcing<const W: usize> {
    /// Force density per component (the uniform part included).
    pub(super) f: [[f64; W]; 3],
    /// Mass source.
    pub(super) s: [f64; W],
}

#[inline(always)]
pub(super) fn chunk_forcing<const W: usize>(forcing: &Forcing, idx: usize) -> ChunkForcing<W> {
    let mut f = [[0.0; W]; 3];
    for a in 0..3 {
        let u = forcing.uniform_force[a];
        match forcing.force {
            Some(field) => {
                let v = load::<W>(&field.comp[a], idx);
                for l in 0..W {
                    f[a][l] = u + v[l];
                }
            }
            None => f[a] = [u; W],
        }
    }
    let s = match forcing.mass_source {
        Some(src) => load::<W>(&src.data, idx),
        None => [0.0; W],
    };
    ChunkForcing { f, s }
}

/// `a·b + c`, fused (one rounding) in the builds for CPUs with FMA.
#[inline(always)]
fn madd<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// Steps 1–6 of the scheme for `W` nodes, in place: `n` holds the arriving populations
/// (deviations from rest, direction-major) on entry and the leaving ones on exit; the node
/// values are written to `rho` and `u`. The same arithmetic as `collision::collide`, with the
/// moment transforms factored over opposite pairs (see the module documentation).
#[inline(always)]
pub(super) fn collide_lanes<const W: usize, const FMA: bool>(
    n: &mut [[f64; W]; Q],
    cf: &ChunkForcing<W>,
    k: &Coeffs,
    rho_out: &mut [f64; W],
    u_out: &mut [[f64; W]; 3],
) {
    let fm = madd::<FMA>;
    for l in 0..W {
        // pair sums and differences: 0 x, 1 y, 2 z, 3 (x+y), 4 (x−y), 5 (x+z), 6 (x−z), 7 (y+z), 8 (y−z)
        let s0 = n[0][l] + n[1][l];
        let d0 = n[0][l] - n[1][l];
        let s1 = n[2][l] + n[3][l];
        let d1 = n[2][l] - n[3][l];
        let s2 = n[4][l] + n[5][l];
        let d2 = n[4][l] - n[5][l];
        let s3 = n[6][l] + n[7][l];
        let d3 = n[6][l] - n[7][l];
        let s4 = n[8][l] + n[9][l];
        let d4 = n[8][l] - n[9][l];
        let s5 = n[10][l] + n[11][l];
        let d5 = n[10][l] - n[11][l];
        let s6 = n[12][l] + n[13][l];
        let d6 = n[12][l] - n[13][l];
        let s7 = n[14][l] + n[15][l];
        let d7 = n[14][l] - n[15][l];
        let s8 = n[16][l] + n[17][l];
        let d8 = n[16][l] - n[17][l];
        // forward transform (dual rows of scheme note §2)
        let sxy = s3 + s4;
        let sxz = s5 + s6;
        let syz = s7 + s8;
        let sfaces = s0 + s1 + s2;
        let drho = sfaces + (sxy + sxz + syz);
        let dxy = d3 + d4;
        let exy = d3 - d4;
        let dxz = d5 + d6;
        let exz = d5 - d6;
        let dyz = d7 + d8;
        let eyz = d7 - d8;
        let jx = d0 + dxy + dxz;
        let jy = d1 + exy + dyz;
        let jz = d2 + exz + eyz;
        let pxx = (sxy + sxz) - (s1 + s2);
        let pyy = (sxy + syz) - (s0 + s2);
        let pzz = (sxz + syz) - (s0 + s1);
        let pxy = s3 - s4;
        let pxz = s5 - s6;
        let pyz = s7 - s8;
        let t1 = fm(2.0, dxy, -(d0 + dxz));
        let t2 = fm(2.0, exy, -(d1 + dyz));
        let t3 = 3.0 * (dxz - d0);
        let t4 = 3.0 * (dyz - d1);
        let t5 = fm(-2.0, d2, exz + eyz);
        let t6 = 3.0 * (eyz - exz);
        let f1 = fm(0.5, (s0 + s1) + (sxz + syz), -(s2 + sxy));
        let f2 = 1.5 * ((s0 - s1) + (syz - sxz));
        // node values (step 2)
        let fx = cf.f[0][l];
        let fy = cf.f[1][l];
        let fz = cf.f[2][l];
        let fs = cf.s[l];
        let rho_m = RHO0 + drho;
        let inv = 1.0 / rho_m;
        let ux = fm(0.5, fx, jx) * inv;
        let uy = fm(0.5, fy, jy) * inv;
        let uz = fm(0.5, fz, jz) * inv;
        let rho = fm(0.5, fs, rho_m);
        rho_out[l] = rho;
        u_out[0][l] = ux;
        u_out[1][l] = uy;
        u_out[2][l] = uz;
        // relaxation (steps 3–5): post = q + c (pre − q), q = ρ u_a u_b
        let c = k.stress;
        let (rx, ry, rz) = (rho * ux, rho * uy, rho * uz);
        let relax = |a: f64, q: f64| fm(c, a - q, q);
        let pxx = relax(pxx, rx * ux);
        let pyy = relax(pyy, ry * uy);
        let pzz = relax(pzz, rz * uz);
        let pxy = relax(pxy, rx * uy);
        let pxz = relax(pxz, rx * uz);
        let pyz = relax(pyz, ry * uz);
        let drho = drho + fs;
        let jx = fm(ux, fs, jx + fx);
        let jy = fm(uy, fs, jy + fy);
        let jz = fm(uz, fs, jz + fz);
        let g3 = k.g3;
        let (t1, t2, t3, t4, t5, t6) = (g3 * t1, g3 * t2, g3 * t3, g3 * t4, g3 * t5, g3 * t6);
        let (f1, f2) = (k.g4 * f1, k.g4 * f2);
        // inverse transform (step 6). Even part of pair p: ρ + 1.5 Σ_a (2c_a² − 1) α_aa
        // + 6 Σ c_a c_b α_ab + F terms; with S = 1.5 (α_xx + α_yy + α_zz) the diagonal part is
        // ±(3 α_aa − S) for the faces (+) and the edges perpendicular to a (−).
        let s = 1.5 * ((pxx + pyy) + pzz);
        let da = fm(3.0, pxx, -s);
        let db = fm(3.0, pyy, -s);
        let dc = fm(3.0, pzz, -s);
        let gp = drho + f1 + f2;
        let gm = drho + f1 - f2;
        let g2 = fm(-2.0, f1, drho);
        let e0 = gp + da;
        let e1 = gm + db;
        let e2 = g2 + dc;
        let exy_ = g2 - dc;
        let exz_ = gm - db;
        let eyz_ = gp - da;
        let e3 = fm(6.0, pxy, exy_);
        let e4 = fm(-6.0, pxy, exy_);
        let e5 = fm(6.0, pxz, exz_);
        let e6 = fm(-6.0, pxz, exz_);
        let e7 = fm(6.0, pyz, eyz_);
        let e8 = fm(-6.0, pyz, eyz_);
        // odd part: 2 c·j + Σ T_k φ_k(c)
        let o0 = fm(2.0, jx, -(t1 + t3));
        let o1 = fm(2.0, jy, -(t2 + t4));
        let o2 = 2.0 * (jz - t5);
        let o3 = 2.0 * ((jx + jy) + (t1 + t2));
        let o4 = 2.0 * ((jx - jy) + (t1 - t2));
        let a56 = t3 - t1;
        let b56 = t5 - t6;
        let o5 = fm(2.0, jx + jz, a56 + b56);
        let o6 = fm(2.0, jx - jz, a56 - b56);
        let a78 = t4 - t2;
        let b78 = t5 + t6;
        let o7 = fm(2.0, jy + jz, a78 + b78);
        let o8 = fm(2.0, jy - jz, a78 - b78);
        let wf = 1.0 / 12.0;
        let we = 1.0 / 24.0;
        n[0][l] = wf * (e0 + o0);
        n[1][l] = wf * (e0 - o0);
        n[2][l] = wf * (e1 + o1);
        n[3][l] = wf * (e1 - o1);
        n[4][l] = wf * (e2 + o2);
        n[5][l] = wf * (e2 - o2);
        n[6][l] = we * (e3 + o3);
        n[7][l] = we * (e3 - o3);
        n[8][l] = we * (e4 + o4);
        n[9][l] = we * (e4 - o4);
        n[10][l] = we * (e5 + o5);
        n[11][l] = we * (e5 - o5);
        n[12][l] = we * (e6 + o6);
        n[13][l] = we * (e6 - o6);
        n[14][l] = we * (e7 + o7);
        n[15][l] = we * (e7 - o7);
        n[16][l] = we * (e8 + o8);
        n[17][l] = we * (e8 - o8);
    }
}
