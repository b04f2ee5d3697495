//! Four f64 lanes in one AVX register, and the [`Avx`] token that proves the
//! CPU has AVX. Every [`F4`] carries a token, so AVX instructions run only
//! after the run-time feature check found them.

use super::Lane;
use std::arch::x86_64::*;

/// Proof that the CPU runs AVX instructions: only [`Avx::detect`] makes one.
#[derive(Clone, Copy)]
pub(in crate::sim) struct Avx(());

impl Avx {
    /// The token when the CPU has AVX (checked at run time), else `None`.
    #[inline]
    pub(in crate::sim) fn detect() -> Option<Avx> {
        if std::arch::is_x86_feature_detected!("avx") {
            Some(Avx(()))
        } else {
            None
        }
    }
}

/// Four nodes' values, with the proof that AVX may run on them.
#[derive(Clone, Copy)]
pub(in crate::sim) struct F4(__m256d, Avx);

impl F4 {
    /// Lanes `(a, b, c, d)`.
    #[inline(always)]
    pub(in crate::sim) fn new(avx: Avx, a: f64, b: f64, c: f64, d: f64) -> F4 {
        // SAFETY: the `avx` token proves the CPU has AVX.
        F4(unsafe { _mm256_set_pd(d, c, b, a) }, avx)
    }
    /// Lanes `col[0..4]`, in one load.
    #[inline(always)]
    pub(in crate::sim) fn load(avx: Avx, col: &[f64; 4]) -> F4 {
        // SAFETY: the `avx` token proves the CPU has AVX; the unaligned load
        // reads four f64, exactly `col`.
        F4(unsafe { _mm256_loadu_pd(col.as_ptr()) }, avx)
    }
    /// The four lanes, in order.
    #[inline(always)]
    pub(in crate::sim) fn lanes(self) -> [f64; 4] {
        let mut out = [0.0; 4];
        // SAFETY: `self`'s token proves the CPU has AVX; the unaligned store
        // writes four f64, exactly `out`.
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
        out
    }
    /// True when any lane's condition holds.
    #[inline(always)]
    pub(in crate::sim) fn any(m: F4) -> bool {
        // SAFETY: `m`'s token proves the CPU has AVX.
        unsafe { _mm256_movemask_pd(m.0) != 0 }
    }
}

macro_rules! op {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl std::ops::$tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                // SAFETY: `self`'s token proves the CPU has AVX.
                F4(unsafe { $intr(self.0, o.0) }, self.1)
            }
        }
    };
}
op!(Add, add, _mm256_add_pd);
op!(Sub, sub, _mm256_sub_pd);
op!(Mul, mul, _mm256_mul_pd);
op!(Div, div, _mm256_div_pd);

impl Lane for F4 {
    type M = F4;
    #[inline(always)]
    fn splat(self, x: f64) -> Self {
        // SAFETY: `self`'s token proves the CPU has AVX.
        F4(unsafe { _mm256_set1_pd(x) }, self.1)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        // SAFETY: `self`'s token proves the CPU has AVX.
        F4(unsafe { _mm256_sqrt_pd(self.0) }, self.1)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: `self`'s token proves the CPU has AVX.
        F4(
            unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) },
            self.1,
        )
    }
    #[inline(always)]
    fn gt(self, o: Self) -> F4 {
        // SAFETY: `self`'s token proves the CPU has AVX. The comparison is
        // ordered and non-signalling: false with NaN, like `>`.
        F4(unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0) }, self.1)
    }
    #[inline(always)]
    fn select(m: F4, a: Self, b: Self) -> Self {
        // SAFETY: `m`'s token proves the CPU has AVX.
        F4(unsafe { _mm256_blendv_pd(b.0, a.0, m.0) }, m.1)
    }
    #[inline(always)]
    fn and(a: F4, b: F4) -> F4 {
        // SAFETY: `a`'s token proves the CPU has AVX.
        F4(unsafe { _mm256_and_pd(a.0, b.0) }, a.1)
    }
    #[inline(always)]
    fn or(a: F4, b: F4) -> F4 {
        // SAFETY: `a`'s token proves the CPU has AVX.
        F4(unsafe { _mm256_or_pd(a.0, b.0) }, a.1)
    }
    #[inline(always)]
    fn not(a: F4) -> F4 {
        // SAFETY: `a`'s token proves the CPU has AVX.
        F4(
            unsafe { _mm256_xor_pd(a.0, _mm256_castsi256_pd(_mm256_set1_epi64x(-1))) },
            a.1,
        )
    }
}
