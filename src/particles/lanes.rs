//! Lane-generic arithmetic, so that each closure and the integrator are written once and serve
//! both one particle (`f64`, the reference path) and a batch of [`WIDTH`] particles
//! ([`Lanes`], the fast path).
//!
//! Every arithmetic operation of [`Lanes`] and `sqrt` is the same IEEE operation lane by lane,
//! in loops the compiler turns into SIMD instructions; the transcendental functions are the
//! lane-wise polynomials of [`super::lane_math`] (against the C library's, which the `f64` path
//! calls: `exp` and `expm1` within 2 ulps, `ln` within 1, `powf` within `2 + 2|e ln x|`; issue
//! #16). Rust never contracts a product and a sum into a fused
//! multiply-add, and each lane is a pure function of its own inputs, so a particle gets the
//! same bits in any lane of any batch, at any instruction-set level.
//! Branches become masks: a formula with two branches evaluates both and selects per lane.
//! The formulas keep the order of their operations when moved to this form (a product or a
//! sum of two terms may swap its operands: those are commutative in IEEE arithmetic).

use super::lane_math;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Particles per batch of the fast path: eight doubles, one AVX-512 register or two AVX2 ones.
/// Measured alternately on the AVX-512 EPYC (24 Dec 2026), the base case's whole coupled step
/// took 10–18% less time than with four (1 and 2 threads), and with the AVX2 code on the same
/// CPU 1–11% less or 2% more (within the noise). On the AVX2-only EPYC of sessions 1–13 eight
/// was within the noise of four, and on an earlier AVX-512 machine four had been faster (eight
/// spilled more). Each particle's bits do not depend on the width.
pub const WIDTH: usize = 8;

/// `[f(0), f(1), f(2)]`, in that order, always inlined. The closures and the integrator build
/// their three-component values with this and [`map3`] rather than `std::array::from_fn` and
/// `<[T; 3]>::map`: over batches those compiled out of line, at the baseline instruction set,
/// inside the AVX-512 particle chunk (13 calls per batch, each passing three batches through
/// memory; issue #16). The same operations in the same order, so the same bits.
#[inline(always)]
pub fn each3<T>(mut f: impl FnMut(usize) -> T) -> [T; 3] {
    [f(0), f(1), f(2)]
}

/// `[f(a[0]), f(a[1]), f(a[2])]`, in that order, always inlined (see [`each3`]).
#[inline(always)]
pub fn map3<T: Copy, U>(a: [T; 3], mut f: impl FnMut(T) -> U) -> [U; 3] {
    [f(a[0]), f(a[1]), f(a[2])]
}

/// `f(i)` for each lane `i` of a batch, in lane order, as a plain loop (always inlined, where
/// an array constructor's closure is not always: [`each3`]).
#[inline(always)]
pub(super) fn each_lane<T: Copy + Default>(mut f: impl FnMut(usize) -> T) -> [T; WIDTH] {
    let mut out = [T::default(); WIDTH];
    for (i, o) in out.iter_mut().enumerate() {
        *o = f(i);
    }
    out
}

/// A per-lane truth value: `bool` for one particle, [`LaneMask`] for a batch.
pub trait Mask: Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    /// True in every lane.
    fn all(self) -> bool;
    /// True in at least one lane.
    fn any(self) -> bool;
}

impl Mask for bool {
    #[inline(always)]
    fn all(self) -> bool {
        self
    }
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
}

/// A real number, or [`WIDTH`] of them processed together.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// The truth value of a comparison.
    type Mask: Mask;
    /// `x` in every lane.
    fn splat(x: f64) -> Self;
    /// `b` in every lane.
    fn splat_mask(b: bool) -> Self::Mask;
    /// Square root.
    fn sqrt(self) -> Self;
    /// `e^x`.
    fn exp(self) -> Self;
    /// `e^x − 1`, accurate near 0.
    fn exp_m1(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// `x^e` for a constant exponent.
    fn powf(self, e: f64) -> Self;
    /// The smallest integer not below `x`.
    fn ceil(self) -> Self;
    /// `f64::max` per lane (a NaN lane takes the other value).
    fn max(self, other: Self) -> Self;
    /// `f64::min` per lane (a NaN lane takes the other value).
    fn min(self, other: Self) -> Self;
    /// `self == other`.
    fn cmp_eq(self, other: Self) -> Self::Mask;
    /// `self < other`.
    fn cmp_lt(self, other: Self) -> Self::Mask;
    /// `self <= other`.
    fn cmp_le(self, other: Self) -> Self::Mask;
    /// `self > other`.
    fn cmp_gt(self, other: Self) -> Self::Mask;
    /// Finite (not infinite, not NaN).
    fn is_finite(self) -> Self::Mask;
    /// `if mask { a } else { b }` per lane.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// The largest lane.
    fn max_lane(self) -> f64;
}

impl Real for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn splat_mask(b: bool) -> bool {
        b
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        f64::exp(self)
    }
    #[inline(always)]
    fn exp_m1(self) -> Self {
        f64::exp_m1(self)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        f64::ln(self)
    }
    #[inline(always)]
    fn powf(self, e: f64) -> Self {
        f64::powf(self, e)
    }
    #[inline(always)]
    fn ceil(self) -> Self {
        f64::ceil(self)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        f64::min(self, other)
    }
    #[inline(always)]
    fn cmp_eq(self, other: Self) -> bool {
        self == other
    }
    #[inline(always)]
    fn cmp_lt(self, other: Self) -> bool {
        self < other
    }
    #[inline(always)]
    fn cmp_le(self, other: Self) -> bool {
        self <= other
    }
    #[inline(always)]
    fn cmp_gt(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn select(mask: bool, a: Self, b: Self) -> Self {
        if mask {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn max_lane(self) -> f64 {
        self
    }
}

/// [`WIDTH`] values, one per particle of a batch (aligned as one AVX2 register).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct Lanes(pub [f64; WIDTH]);

/// [`WIDTH`] truth values, each all ones (true) or all zeros (false) in 64 bits: the form a
/// SIMD comparison produces and a blend consumes, so masks stay in registers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(C, align(32))]
pub struct LaneMask([u64; WIDTH]);

impl LaneMask {
    /// The mask of `WIDTH` truth values.
    #[inline(always)]
    pub fn new(b: [bool; WIDTH]) -> Self {
        Self(each_lane(|i| Self::bits(b[i])))
    }
    /// Lane `i`'s truth value.
    #[inline(always)]
    pub fn lane(self, i: usize) -> bool {
        self.0[i] != 0
    }
    #[inline(always)]
    fn bits(b: bool) -> u64 {
        (b as u64).wrapping_neg()
    }
}

impl Lanes {
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self(lane_math::map(self.0, f))
    }
    #[inline(always)]
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self(lane_math::zip(self.0, other.0, f))
    }
    #[inline(always)]
    fn test(self, other: Self, f: impl Fn(f64, f64) -> bool) -> LaneMask {
        LaneMask(each_lane(|i| LaneMask::bits(f(self.0[i], other.0[i]))))
    }
}

macro_rules! lane_ops {
    ($($trait:ident $method:ident $op:tt),*) => {$(
        impl $trait for Lanes {
            type Output = Lanes;
            #[inline(always)]
            fn $method(self, other: Lanes) -> Lanes {
                self.zip(other, |a, b| a $op b)
            }
        }
        impl $trait<f64> for Lanes {
            type Output = Lanes;
            #[inline(always)]
            fn $method(self, other: f64) -> Lanes {
                self.map(|a| a $op other)
            }
        }
    )*};
}
lane_ops!(Add add +, Sub sub -, Mul mul *, Div div /);

impl Neg for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn neg(self) -> Lanes {
        self.map(|a| -a)
    }
}

macro_rules! mask_ops {
    ($($trait:ident $method:ident $op:tt),*) => {$(
        impl $trait for LaneMask {
            type Output = LaneMask;
            #[inline(always)]
            fn $method(self, other: LaneMask) -> LaneMask {
                LaneMask(each_lane(|i| self.0[i] $op other.0[i]))
            }
        }
    )*};
}
mask_ops!(BitAnd bitand &, BitOr bitor |);

impl Not for LaneMask {
    type Output = LaneMask;
    #[inline(always)]
    fn not(self) -> LaneMask {
        LaneMask(each_lane(|i| !self.0[i]))
    }
}

impl Mask for LaneMask {
    #[inline(always)]
    fn all(self) -> bool {
        self.0.iter().fold(!0, |acc, &m| acc & m) != 0
    }
    #[inline(always)]
    fn any(self) -> bool {
        self.0.iter().fold(0, |acc, &m| acc | m) != 0
    }
}

impl Real for Lanes {
    type Mask = LaneMask;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Self([x; WIDTH])
    }
    #[inline(always)]
    fn splat_mask(b: bool) -> LaneMask {
        LaneMask([LaneMask::bits(b); WIDTH])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        Self(lane_math::exp(self.0))
    }
    #[inline(always)]
    fn exp_m1(self) -> Self {
        Self(lane_math::exp_m1(self.0))
    }
    #[inline(always)]
    fn ln(self) -> Self {
        Self(lane_math::ln(self.0))
    }
    #[inline(always)]
    fn powf(self, e: f64) -> Self {
        Self(lane_math::powf(self.0, e))
    }
    #[inline(always)]
    fn ceil(self) -> Self {
        self.map(f64::ceil)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        self.zip(other, f64::max)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        self.zip(other, f64::min)
    }
    #[inline(always)]
    fn cmp_eq(self, other: Self) -> LaneMask {
        self.test(other, |a, b| a == b)
    }
    #[inline(always)]
    fn cmp_lt(self, other: Self) -> LaneMask {
        self.test(other, |a, b| a < b)
    }
    #[inline(always)]
    fn cmp_le(self, other: Self) -> LaneMask {
        self.test(other, |a, b| a <= b)
    }
    #[inline(always)]
    fn cmp_gt(self, other: Self) -> LaneMask {
        self.test(other, |a, b| a > b)
    }
    #[inline(always)]
    fn is_finite(self) -> LaneMask {
        LaneMask(each_lane(|i| LaneMask::bits(self.0[i].is_finite())))
    }
    #[inline(always)]
    fn select(mask: LaneMask, a: Self, b: Self) -> Self {
        // a bitwise blend: the bits of `a` where the mask is all ones, of `b` where zeros
        Self(each_lane(|i| {
            f64::from_bits((a.0[i].to_bits() & mask.0[i]) | (b.0[i].to_bits() & !mask.0[i]))
        }))
    }
    #[inline(always)]
    fn max_lane(self) -> f64 {
        self.0.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each lane operation gives the bits of the scalar operation (the transcendental
    /// functions: those of [`lane_math`], whose accuracy its own tests bound).
    #[test]
    fn lanes_equal_scalars_bit_for_bit() {
        let all_x = [0.3, -1.7, 2.5e-9, 1e300, -0.0, 7.25, f64::NAN, 1e-310];
        let all_y = [1.1, 0.2, -3.0, 1e-300, 2.0, 7.25, 1.0, f64::INFINITY];
        let lanes = |v: &[f64]| -> [f64; WIDTH] { std::array::from_fn(|i| v[i % v.len()]) };
        for (cx, cy) in all_x.chunks(WIDTH).zip(all_y.chunks(WIDTH)) {
            let (xs, ys) = (lanes(cx), lanes(cy));
            let (a, b) = (Lanes(xs), Lanes(ys));
            let same = |l: Lanes, f: &dyn Fn(f64, f64) -> f64| {
                for i in 0..WIDTH {
                    assert_eq!(l.0[i].to_bits(), f(xs[i], ys[i]).to_bits(), "lane {i}");
                }
            };
            same(a + b, &|x, y| x + y);
            same(a - b, &|x, y| x - y);
            same(a * b, &|x, y| x * y);
            same(a / b, &|x, y| x / y);
            same(a * 0.3, &|x, _| x * 0.3);
            same(-a, &|x, _| -x);
            same(a.sqrt(), &|x, _| x.sqrt());
            let one = |f: fn([f64; WIDTH]) -> [f64; WIDTH]| move |x: f64, _| f([x; WIDTH])[0];
            same(a.exp(), &one(lane_math::exp));
            same(a.exp_m1(), &one(lane_math::exp_m1));
            same(a.ln(), &one(lane_math::ln));
            same(a.powf(-2.65), &|x, _| lane_math::powf([x; WIDTH], -2.65)[0]);
            same(a.ceil(), &|x, _| x.ceil());
            same(a.max(b), &|x, y| x.max(y));
            same(a.min(b), &|x, y| x.min(y));
            same(Real::select(a.cmp_lt(b), a, b), &|x, y| {
                if x < y {
                    x
                } else {
                    y
                }
            });
            let eq: [bool; WIDTH] = std::array::from_fn(|i| xs[i] == ys[i]);
            let le: [bool; WIDTH] = std::array::from_fn(|i| xs[i] <= ys[i]);
            let gt: [bool; WIDTH] = std::array::from_fn(|i| xs[i] > ys[i]);
            assert_eq!(a.cmp_eq(b), LaneMask::new(eq));
            assert_eq!(a.cmp_le(b), LaneMask::new(le));
            assert_eq!(a.cmp_gt(b), LaneMask::new(gt));
            assert_eq!(a.is_finite(), LaneMask::new(xs.map(f64::is_finite)));
            let m = a.cmp_le(b);
            for i in 0..WIDTH {
                assert_eq!(m.lane(i), le[i]);
            }
            assert_eq!(m.any(), le.iter().any(|&t| t));
            assert_eq!(m.all(), le.iter().all(|&t| t));
            assert!(!(m & !m).any());
            assert!((m | !m).all());
            assert_eq!(
                b.max_lane(),
                ys.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            );
        }
        assert!(LaneMask::new([true; WIDTH]).all() && !(!LaneMask::new([true; WIDTH])).any());
    }
}
