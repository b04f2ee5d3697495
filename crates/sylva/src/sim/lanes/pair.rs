//! Two f64 lanes as a plain pair, where SSE2 is not available (the compiler
//! may still vectorise it).

use super::Lane;

/// Two nodes' values.
#[derive(Clone, Copy)]
pub(in crate::sim) struct F2([f64; 2]);

impl F2 {
    /// Lanes `(a, b)`.
    #[inline(always)]
    pub(in crate::sim) fn new(a: f64, b: f64) -> F2 {
        F2([a, b])
    }
    /// The two lanes, in order.
    #[inline(always)]
    pub(in crate::sim) fn lanes(self) -> [f64; 2] {
        self.0
    }
    /// True when either lane's condition holds.
    #[inline(always)]
    pub(in crate::sim) fn any(m: [bool; 2]) -> bool {
        m[0] | m[1]
    }
}

macro_rules! op {
    ($tr:ident, $f:ident, $o:tt) => {
        impl std::ops::$tr for F2 {
            type Output = F2;
            #[inline(always)]
            fn $f(self, o: F2) -> F2 {
                F2([self.0[0] $o o.0[0], self.0[1] $o o.0[1]])
            }
        }
    };
}
op!(Add, add, +);
op!(Sub, sub, -);
op!(Mul, mul, *);
op!(Div, div, /);

impl Lane for F2 {
    type M = [bool; 2];
    #[inline(always)]
    fn splat(self, x: f64) -> Self {
        F2([x, x])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F2([self.0[0].sqrt(), self.0[1].sqrt()])
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F2([self.0[0].abs(), self.0[1].abs()])
    }
    #[inline(always)]
    fn gt(self, o: Self) -> [bool; 2] {
        [self.0[0] > o.0[0], self.0[1] > o.0[1]]
    }
    #[inline(always)]
    fn select(m: [bool; 2], a: Self, b: Self) -> Self {
        F2([
            if m[0] { a.0[0] } else { b.0[0] },
            if m[1] { a.0[1] } else { b.0[1] },
        ])
    }
    #[inline(always)]
    fn and(a: [bool; 2], b: [bool; 2]) -> [bool; 2] {
        [a[0] & b[0], a[1] & b[1]]
    }
    #[inline(always)]
    fn or(a: [bool; 2], b: [bool; 2]) -> [bool; 2] {
        [a[0] | b[0], a[1] | b[1]]
    }
    #[inline(always)]
    fn not(a: [bool; 2]) -> [bool; 2] {
        [!a[0], !a[1]]
    }
}
