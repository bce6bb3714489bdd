//! `exp`, `expm1`, `ln` and `powf` for the [`WIDTH`] lanes of the fast particle path, in
//! arithmetic the compiler turns into SIMD instructions (issue #16: the closures called the C
//! library once per lane, which spilled every register of the batch around each call).
//!
//! The methods are the classical ones of fdlibm (Sun Microsystems, 1993), which the C
//! libraries descend from:
//! * `e^x`, `e^x − 1`: `x = n ln 2 + r`, `|r| ≤ ln 2 / 2` (Cody–Waite reduction with fdlibm's
//!   two-part `ln 2`), `p(r) = e^r − 1` by its Taylor series to `r^13/13!` (truncation below
//!   `1e-17 |r|`), then `e^x = 2^n + 2^n p` and `e^x − 1 = (2^n − 1) + 2^n p` (`2^n − 1` exact
//!   for the `n` where it matters, so `e^x − 1` keeps its relative accuracy near 0: `n = 0`
//!   there and the result is `p(x)` itself);
//! * `ln x`: `x = 2^k m`, `√½ ≤ m < √2`, `f = m − 1`, `s = f/(2 + f)`, `ln(1 + f) = f − f²/2 +
//!   s (f²/2 + R(s²))` with fdlibm's minimax polynomial `R` (`e_log.c`, error below 2^−58.45);
//! * `x^e = e^{e ln x}`.
//!
//! Measured maximum errors against the C library over the ranges used (`tests` below):
//! `exp` and `expm1` within 2 units in the last place, `ln` within 1 (absolute error `2^−53`
//! near `x = 1`, where `ln x → 0`), `powf` within `2 + 2 |e ln x|` units (the rounding of
//! `ln x` and of the product, scaled by `e^y`'s condition `|y|`).
//!
//! The polynomials' steps `a·b + c` are fused multiply-adds (`f64::mul_add`, one rounding;
//! issue #16 allows it on the fast path): the FMA instruction in the AVX2 and AVX-512 builds,
//! which all have it, and the C library's correctly rounded `fma` in the x86-64 baseline's
//! (slower, the same bits). Each lane is a pure function of its own input, so a particle's bits
//! depend neither on the other particles of its batch nor on the instruction-set level.
//! Arguments outside the polynomial ranges (`|x| > 708` for `exp`, a `ln` argument that is not
//! a positive normal number, NaN, infinities) take the C library's value in that lane.

use super::lanes::{each_lane, WIDTH};

type V = [f64; WIDTH];

/// `ln 2`'s leading 32 bits (fdlibm's `ln2_hi`: `n · LN2_HI` is exact for `|n| < 2^20`).
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
/// `ln 2 − LN2_HI`.
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
/// `1 / ln 2`.
const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// `1.5 · 2^52`: adding it rounds to the nearest integer and leaves that integer in the low
/// bits of the sum.
const ROUND: f64 = 6_755_399_441_055_744.0;
/// Beyond this `|x|`, `e^x` takes the C library's value (`2^n` of the reduction stays normal).
const EXP_LIMIT: f64 = 708.0;

/// fdlibm's `Lg1 … Lg7` (`e_log.c`, given there in decimal and as these bit patterns).
const LG: [f64; 7] = [
    f64::from_bits(0x3fe5_5555_5555_5593),
    f64::from_bits(0x3fd9_9999_9997_fa04),
    f64::from_bits(0x3fd2_4924_9422_9359),
    f64::from_bits(0x3fcc_71c5_1d8e_78af),
    f64::from_bits(0x3fc7_4664_96cb_03de),
    f64::from_bits(0x3fc3_9a09_d078_c69f),
    f64::from_bits(0x3fc2_f112_df3e_5244),
];

/// `1/k!` for k = 2 … 13, highest first (the Horner order of `p`).
const INV_FACTORIAL: [f64; 12] = [
    1.0 / 6_227_020_800.0,
    1.0 / 479_001_600.0,
    1.0 / 39_916_800.0,
    1.0 / 3_628_800.0,
    1.0 / 362_880.0,
    1.0 / 40_320.0,
    1.0 / 5_040.0,
    1.0 / 720.0,
    1.0 / 120.0,
    1.0 / 24.0,
    1.0 / 6.0,
    0.5,
];

/// `f` lane by lane: one operation over the whole batch. The functions below are written
/// as sequences of such whole-batch steps, not as one loop over the lanes with the whole formula
/// inside: the compiler turns each step into one 4-wide instruction, where it split the
/// per-lane loops into 2-wide and scalar parts (issue #16; the same operations in the same
/// order per lane, so the same bits). [`super::lanes::Lanes`]' arithmetic is built on these
/// two.
#[inline(always)]
pub(super) fn map(x: V, f: impl Fn(f64) -> f64) -> V {
    each_lane(|i| f(x[i]))
}

/// `f` lane by lane over two batches.
#[inline(always)]
pub(super) fn zip(a: V, b: V, f: impl Fn(f64, f64) -> f64) -> V {
    each_lane(|i| f(a[i], b[i]))
}

/// Whether `f` holds in any lane.
#[inline(always)]
fn any(x: V, f: impl Fn(f64) -> bool) -> bool {
    x.iter().fold(false, |acc, &v| acc | f(v))
}

/// `(2^n, e^r − 1)` with `x = n ln 2 + r` (valid for `|x| ≤ EXP_LIMIT`).
#[inline(always)]
fn reduced(x: V) -> (V, V) {
    let t = map(x, |x| x.mul_add(LOG2_E, ROUND));
    let n = map(t, |t| t - ROUND);
    let r = zip(x, n, |x, n| (-n).mul_add(LN2_LO, (-n).mul_add(LN2_HI, x)));
    // r + r² (1/2 + r/6 + … + r^11/13!)
    let mut q = [INV_FACTORIAL[0]; WIDTH];
    for c in &INV_FACTORIAL[1..] {
        q = zip(q, r, |q, r| q.mul_add(r, *c));
    }
    let p = zip(r, q, |r, q| (r * r).mul_add(q, r));
    let scale = map(t, |t| {
        let n_int = t.to_bits().wrapping_sub(ROUND.to_bits()) as i64;
        f64::from_bits(((n_int + 1023) as u64) << 52)
    });
    (scale, p)
}

/// Whether `x` is in the range of the polynomial `exp` (false for NaN).
#[inline(always)]
fn exp_domain(x: f64) -> bool {
    x.abs() <= EXP_LIMIT
}

/// `combine(2^n, e^r − 1)` per lane, the C library's `library` outside [`exp_domain`].
#[inline(always)]
fn from_reduced(x: V, combine: impl Fn(f64, f64) -> f64, library: fn(f64) -> f64) -> V {
    let (scale, p) = reduced(map(x, |x| x.clamp(-EXP_LIMIT, EXP_LIMIT)));
    let mut out = zip(scale, p, combine);
    if any(x, |x| !exp_domain(x)) {
        library_where(&mut out, x, |x| !exp_domain(x), library);
    }
    out
}

/// `e^x` per lane.
#[inline(always)]
pub fn exp(x: V) -> V {
    from_reduced(x, |scale, p| scale.mul_add(p, scale), f64::exp)
}

/// `e^x − 1` per lane, accurate near 0.
#[inline(always)]
pub fn exp_m1(x: V) -> V {
    from_reduced(x, |scale, p| scale.mul_add(p, scale - 1.0), f64::exp_m1)
}

/// Whether `x` is a positive normal finite number (the domain of the polynomial `ln`).
#[inline(always)]
fn ln_domain(x: f64) -> bool {
    (f64::MIN_POSITIVE..=f64::MAX).contains(&x)
}

/// `ln x` per lane.
#[inline(always)]
pub fn ln(x: V) -> V {
    const MANTISSA: u64 = (1 << 52) - 1;
    const ONE: u64 = 1023 << 52;
    // the exponent field as a double: its 11 bits in the mantissa of 2^52, minus 2^52
    const TWO_52: f64 = 4_503_599_627_370_496.0;
    let xi = map(x, |x| if ln_domain(x) { x } else { 1.0 });
    let m1 = map(xi, |x| f64::from_bits((x.to_bits() & MANTISSA) | ONE)); // in [1, 2)
    let k1 = map(xi, |x| {
        f64::from_bits((x.to_bits() >> 52) | TWO_52.to_bits()) - TWO_52 - 1023.0
    });
    let high = |m1: f64| m1 > std::f64::consts::SQRT_2;
    let m = map(m1, |m1| if high(m1) { m1 * 0.5 } else { m1 });
    let k = zip(m1, k1, |m1, k1| if high(m1) { k1 + 1.0 } else { k1 });
    let f = map(m, |m| m - 1.0);
    let s = map(f, |f| f / (2.0 + f));
    let z = map(s, |s| s * s);
    let w = map(z, |z| z * z);
    let t1 = map(w, |w| w * w.mul_add(w.mul_add(LG[5], LG[3]), LG[1]));
    let t2 = zip(z, w, |z, w| {
        z * w.mul_add(w.mul_add(w.mul_add(LG[6], LG[4]), LG[2]), LG[0])
    });
    let r = zip(t2, t1, |t2, t1| t2 + t1);
    let hfsq = map(f, |f| 0.5 * f * f);
    let inner = zip(s, zip(hfsq, r, |h, r| h + r), |s, hr| s * hr);
    let lo = zip(inner, k, |inner, k| k.mul_add(LN2_LO, inner));
    let hi = zip(hfsq, lo, |h, lo| h - lo);
    let mut out: V = each_lane(|i| k[i].mul_add(LN2_HI, -(hi[i] - f[i])));
    if any(x, |x| !ln_domain(x)) {
        library_where(&mut out, x, |x| !ln_domain(x), f64::ln);
    }
    out
}

/// `x^e` per lane, as `e^{e ln x}` (the C library's `pow` where `x` is not a positive normal
/// number or `e ln x` leaves the range of [`exp`]).
#[inline(always)]
pub fn powf(x: V, e: f64) -> V {
    let l = ln(x);
    let y = map(l, |l| e * l);
    let mut out = exp(y);
    let special = |i: usize| !ln_domain(x[i]) || !exp_domain(y[i]);
    // (the test over all lanes as two whole-batch reductions, not one that stops at the first
    // special lane: that compiled to ~7 instructions per particle, issue #16)
    if any(x, |x| !ln_domain(x)) | any(y, |y| !exp_domain(y)) {
        for (i, o) in out.iter_mut().enumerate() {
            if special(i) {
                *o = x[i].powf(e);
            }
        }
    }
    out
}

/// Replaces the lanes where `outside` holds by the C library's `f`.
#[cold]
#[inline(never)]
fn library_where(out: &mut V, x: V, outside: impl Fn(f64) -> bool, f: fn(f64) -> f64) {
    for i in 0..WIDTH {
        if outside(x[i]) {
            out[i] = f(x[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// `|a − b|` in units in the last place of `b`.
    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        let ulp = f64::from_bits(b.abs().to_bits() + 1) - b.abs();
        (a - b).abs() / ulp
    }

    /// The largest error in ulps of `ours` against the C library's `lib` over `xs`.
    fn worst(xs: &[f64], ours: fn(V) -> V, lib: impl Fn(f64) -> f64) -> (f64, f64) {
        let mut worst = (0.0, f64::NAN);
        for chunk in xs.chunks(WIDTH) {
            let v: V = std::array::from_fn(|i| chunk[i % chunk.len()]);
            let got = ours(v);
            for i in 0..chunk.len() {
                let e = ulps(got[i], lib(v[i]));
                if e > worst.0 {
                    worst = (e, v[i]);
                }
            }
        }
        worst
    }

    fn uniform(lo: f64, hi: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        (0..n).map(|_| rng.random_range(lo..hi)).collect()
    }

    fn log_uniform(lo: f64, hi: f64, n: usize, seed: u64) -> Vec<f64> {
        uniform(lo.ln(), hi.ln(), n, seed)
            .into_iter()
            .map(f64::exp)
            .collect()
    }

    #[test]
    fn exp_within_two_ulps_over_its_range() {
        let mut xs = uniform(-EXP_LIMIT, EXP_LIMIT, 200_000, 1);
        xs.extend(uniform(-1.0, 1.0, 200_000, 2));
        xs.extend(log_uniform(1e-300, 1.0, 50_000, 3));
        xs.extend([
            0.0,
            -0.0,
            0.5 * std::f64::consts::LN_2,
            1.0,
            -1.0,
            700.0,
            -700.0,
        ]);
        let (e, at) = worst(&xs, exp, f64::exp);
        assert!(e <= 2.0, "exp: {e} ulps at {at}");
    }

    #[test]
    fn exp_m1_within_two_ulps_including_near_zero() {
        let mut xs = uniform(-EXP_LIMIT, EXP_LIMIT, 200_000, 4);
        xs.extend(uniform(-2.0, 2.0, 200_000, 5));
        let tiny = log_uniform(1e-300, 0.5, 100_000, 6);
        xs.extend(tiny.iter().map(|x| -x));
        xs.extend(tiny);
        let (e, at) = worst(&xs, exp_m1, f64::exp_m1);
        assert!(e <= 2.0, "expm1: {e} ulps at {at}");
    }

    #[test]
    fn ln_within_one_ulp_or_2_pow_minus_53_absolute() {
        let mut xs = log_uniform(f64::MIN_POSITIVE, f64::MAX, 200_000, 7);
        xs.extend(uniform(0.5, 2.0, 200_000, 8));
        xs.extend(uniform(0.99, 1.01, 100_000, 9));
        let mut worst_rel = (0.0, f64::NAN);
        for chunk in xs.chunks(WIDTH) {
            let v: V = std::array::from_fn(|i| chunk[i % chunk.len()]);
            let got = ln(v);
            for i in 0..chunk.len() {
                let want = v[i].ln();
                // near x = 1 the value vanishes: there the error is absolute
                let e = ulps(got[i], want).min((got[i] - want).abs() / 2f64.powi(-53));
                if e > worst_rel.0 {
                    worst_rel = (e, v[i]);
                }
            }
        }
        assert!(worst_rel.0 <= 1.0, "ln: {} at {}", worst_rel.0, worst_rel.1);
        assert_eq!(ln([1.0; WIDTH]), [0.0; WIDTH]);
    }

    /// The exponents of the closures: the hindrance (±2.65), Schiller–Naumann (0.687),
    /// McLaughlin's ε⁵.
    #[test]
    fn powf_within_two_plus_twice_e_ln_x_ulps() {
        let xs = log_uniform(1e-6, 1e6, 100_000, 10);
        let near_one = uniform(0.5, 1.0, 100_000, 11);
        for e in [-2.65, 2.65, 0.687, 5.0] {
            for x in xs.iter().chain(&near_one) {
                let got = powf([*x; WIDTH], e)[0];
                let bound = 2.0 + 2.0 * (e * x.ln()).abs();
                let err = ulps(got, x.powf(e));
                assert!(err <= bound, "{x}^{e}: {err} ulps (bound {bound})");
            }
        }
        assert_eq!(powf([1.0; WIDTH], -2.65), [1.0; WIDTH]);
    }

    /// Outside the polynomial ranges every lane takes the C library's value, and the other
    /// lanes of the batch keep theirs.
    #[test]
    fn special_arguments_take_the_library_value_lane_by_lane() {
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        let x = [800.0, -800.0, f64::NAN, 0.25, 0.25, 0.25, 0.25, 0.25];
        let (e, m1) = (exp(x), exp_m1(x));
        for i in 0..3 {
            assert!(
                same(e[i], x[i].exp()) && same(m1[i], x[i].exp_m1()),
                "lane {i}"
            );
        }
        for i in 3..WIDTH {
            assert_eq!(e[i], exp([0.25; WIDTH])[0], "lane {i}");
            assert_eq!(m1[i], exp_m1([0.25; WIDTH])[0], "lane {i}");
        }
        let y = [
            0.0,
            -1.0,
            f64::INFINITY,
            1e-310,
            -0.0,
            f64::NAN,
            f64::NEG_INFINITY,
            5e-324,
        ];
        let (l, p) = (ln(y), powf(y, -2.65));
        for i in 0..WIDTH {
            assert!(
                same(l[i], y[i].ln()) && same(p[i], y[i].powf(-2.65)),
                "lane {i}"
            );
        }
    }
}
