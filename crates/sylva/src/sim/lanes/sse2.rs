//! Two f64 lanes in one SSE2 register. SSE2 is part of the x86_64 baseline
//! (this module is compiled only where the target enables it), so every
//! intrinsic here runs on any CPU the crate runs on.

use super::Lane;
use std::arch::x86_64::*;

/// Two nodes' values.
#[derive(Clone, Copy)]
pub(in crate::sim) struct F2(__m128d);

impl F2 {
    /// Lanes `(a, b)`.
    #[inline(always)]
    pub(in crate::sim) fn new(a: f64, b: f64) -> F2 {
        // SAFETY: SSE2 is enabled for the target (see the module docs).
        F2(unsafe { _mm_set_pd(b, a) })
    }
    /// The two lanes, in order.
    #[inline(always)]
    pub(in crate::sim) fn lanes(self) -> [f64; 2] {
        let mut out = [0.0; 2];
        // SAFETY: SSE2 is enabled for the target; the unaligned store writes
        // two f64, exactly `out`.
        unsafe { _mm_storeu_pd(out.as_mut_ptr(), self.0) };
        out
    }
    /// True when either lane's condition holds.
    #[inline(always)]
    pub(in crate::sim) fn any(m: F2) -> bool {
        // SAFETY: SSE2 is enabled for the target.
        unsafe { _mm_movemask_pd(m.0) != 0 }
    }
}

macro_rules! op {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl std::ops::$tr for F2 {
            type Output = F2;
            #[inline(always)]
            fn $f(self, o: F2) -> F2 {
                // SAFETY: SSE2 is enabled for the target.
                F2(unsafe { $intr(self.0, o.0) })
            }
        }
    };
}
op!(Add, add, _mm_add_pd);
op!(Sub, sub, _mm_sub_pd);
op!(Mul, mul, _mm_mul_pd);
op!(Div, div, _mm_div_pd);

impl Lane for F2 {
    type M = F2;
    #[inline(always)]
    fn splat(self, x: f64) -> Self {
        // SAFETY: SSE2 is enabled for the target.
        F2(unsafe { _mm_set1_pd(x) })
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        // SAFETY: SSE2 is enabled for the target.
        F2(unsafe { _mm_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: SSE2 is enabled for the target.
        F2(unsafe { _mm_andnot_pd(_mm_set1_pd(-0.0), self.0) })
    }
    #[inline(always)]
    fn gt(self, o: Self) -> F2 {
        // SAFETY: SSE2 is enabled for the target.
        F2(unsafe { _mm_cmpgt_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn select(m: F2, a: Self, b: Self) -> Self {
        // SAFETY: SSE2 is enabled for the target.
        F2(unsafe { _mm_or_pd(_mm_and_pd(m.0, a.0), _mm_andnot_pd(m.0, b.0)) })
    }
    #[inline(always)]
    fn and(a: F2, b: F2) -> F2 {
        // SAFETY: SSE2 is enabled for the target.
        F2(unsafe { _mm_and_pd(a.0, b.0) })
    }
    #[inline(always)]
    fn or(a: F2, b: F2) -> F2 {
        // SAFETY: SSE2 is enabled for the target.
        F2(unsafe { _mm_or_pd(a.0, b.0) })
    }
    #[inline(always)]
    fn not(a: F2) -> F2 {
        // SAFETY: SSE2 is enabled for the target.
        F2(unsafe { _mm_xor_pd(a.0, _mm_castsi128_pd(_mm_set1_epi64x(-1))) })
    }
}
