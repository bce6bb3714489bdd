//! The instruction-set levels of the fast path and the one way its hot functions are compiled
//! for each: `simd_variants!` compiles a body for the x86-64 baseline, AVX2 and AVX-512 (both
//! with FMA enabled) and chooses among them at run time, so no `target-cpu=native` is needed.
//!
//! Enabling FMA never changes a result by itself: Rust does not contract a product and a sum
//! into a fused multiply-add, so only the bodies that ask for one (`f64::mul_add`) use it.

/// Instruction-set level of the chunk code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimdLevel {
    /// x86-64 baseline (SSE2); the fluid kernel in chunks of 4 nodes, without FMA.
    Baseline,
    /// AVX2 with FMA; the fluid kernel in chunks of 4.
    Avx2,
    /// AVX-512F with FMA; the fluid kernel in chunks of 8.
    Avx512,
}

impl SimdLevel {
    /// The widest level this CPU supports.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            let fma = std::arch::is_x86_feature_detected!("fma");
            // AVX-512F CPUs have AVX2, but a virtual machine may hide it: ask for both
            if fma
                && std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx2")
            {
                return SimdLevel::Avx512;
            }
            if fma && std::arch::is_x86_feature_detected!("avx2") {
                return SimdLevel::Avx2;
            }
        }
        SimdLevel::Baseline
    }

    /// This level if the CPU supports it, the baseline otherwise.
    pub fn supported_or_baseline(self) -> Self {
        let best = Self::detect();
        let ok = match self {
            SimdLevel::Baseline => true,
            SimdLevel::Avx2 => best != SimdLevel::Baseline,
            SimdLevel::Avx512 => best == SimdLevel::Avx512,
        };
        if ok {
            self
        } else {
            SimdLevel::Baseline
        }
    }
}

/// Compiles a body once per [`SimdLevel`] in a module `name` with
/// `unsafe fn run(level, args…)` that calls the variant for `level`:
///
/// ```text
/// simd_variants! {
///     /// docs of the module
///     name [generic parameters] (arg: Type, …) -> Return {
///         baseline: expr, avx2: expr, avx512: expr,
///     }
/// }
/// ```
///
/// The bodies see the arguments by name. `run`'s safety contract: `level` is supported by this
/// CPU ([`SimdLevel::detect`] found it, or a lower one), and whatever the bodies require.
macro_rules! simd_variants {
    (
        $(#[$doc:meta])*
        $name:ident [$($gen:tt)*] ($($arg:ident : $ty:ty),* $(,)?) $(-> $ret:ty)? {
            baseline: $baseline:expr,
            avx2: $avx2:expr,
            avx512: $avx512:expr $(,)?
        }
    ) => {
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        mod $name {
            use super::*;

            #[inline(never)]
            unsafe fn baseline<$($gen)*>($($arg: $ty),*) $(-> $ret)? {
                $baseline
            }

            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma")]
            #[inline(never)]
            unsafe fn avx2<$($gen)*>($($arg: $ty),*) $(-> $ret)? {
                $avx2
            }

            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f,fma")]
            #[inline(never)]
            unsafe fn avx512<$($gen)*>($($arg: $ty),*) $(-> $ret)? {
                $avx512
            }

            /// Runs the variant of `level`.
            ///
            /// # Safety
            /// `level` is supported by this CPU, and the arguments meet the body's own
            /// requirements.
            pub(super) unsafe fn run<$($gen)*>(
                level: $crate::fluid::simd::SimdLevel,
                $($arg: $ty),*
            ) $(-> $ret)? {
                use $crate::fluid::simd::SimdLevel;
                match level {
                    // SAFETY: the caller guarantees the CPU has these features
                    #[cfg(target_arch = "x86_64")]
                    SimdLevel::Avx512 => unsafe { avx512($($arg),*) },
                    // SAFETY: as above
                    #[cfg(target_arch = "x86_64")]
                    SimdLevel::Avx2 => unsafe { avx2($($arg),*) },
                    // SAFETY: the body's own requirements are the caller's
                    _ => unsafe { baseline($($arg),*) },
                }
            }
        }
    };
}
pub(crate) use simd_variants;

/// f64 values in one 64-byte cache line.
pub(crate) const LINE_F64: usize = 8;

/// How far ahead of a chunk, in values along its row, each sweep of the fast kernel (and the
/// arriving moments' pass, `layout::inner_moments`) asks for the lines of its 18 population
/// streams ([`prefetch`], once per cache line; past a row's end the hint falls on
/// the next rows, which the sweep reaches next). Without it the hardware prefetchers, which
/// follow fewer streams than 18 (or 36 in the B step), left a sweep of 128³ waiting on memory.
/// Measured alternately at 1 / 2 threads, MLUPS (AVX-512 EPYC, 24 Dec 2026): 128³ 79 / 142
/// without, 173 / 305 at 128 values ahead (157 / — at 32, 170 / 297 at 64, 168 / — at 256);
/// 64³ 115 / 227 → 166 / 317; 50³ 158 / 279 → 158 / 302. A hint changes no value.
pub(crate) const PREFETCH_AHEAD: usize = 128;

/// Asks the CPU to bring the cache line holding `p` into its L1 cache: a hint, which changes
/// no value and never faults, whatever the address (a no-op off x86-64).
///
/// The fast kernel's sweeps read and write 18 population streams at once, more than the
/// hardware prefetchers follow: without the hint a sweep of a grid beyond the caches waits on
/// memory (issue #16; measured at [`PREFETCH_AHEAD`]).
#[inline(always)]
pub(crate) fn prefetch(p: *const f64) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: SSE is in the x86-64 baseline, and a prefetch reads nothing the program sees
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p.cast())
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}
