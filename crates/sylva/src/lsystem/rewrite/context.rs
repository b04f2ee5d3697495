//! Context matching on bracketed parametric strings, as ABOP section 1.8
//! defines it: the left context skips complete branches and steps out of
//! the branch the module is in; the right context skips branches unless the
//! pattern enters one with `[`, and a `]` of the string ends it (it never runs
//! past the end of its branch). Symbols of `ignore:` are skipped both ways.
//!
//! [`Nav`] holds each module's value offset and each bracket's partner, built
//! once per iteration in one pass, so skipping a branch is one step and a
//! match costs the modules it looks at, whatever the branches' sizes.

use crate::lsystem::abop::{CtxModule, RightItem};

/// No partner: an unmatched bracket.
const NONE: u32 = u32::MAX;

/// A parametric string with its navigation arrays.
pub(super) struct Nav<'a> {
    pub syms: &'a [u8],
    pub arities: &'a [u8],
    pub values: &'a [f64],
    /// Offset of each module's first value.
    offsets: Vec<u32>,
    /// The matching bracket of each `[` and `]` (NONE elsewhere or unmatched).
    partner: Vec<u32>,
    ignore: [bool; 256],
}

impl<'a> Nav<'a> {
    /// Builds the offsets and bracket partners of a string (one pass).
    pub fn new(syms: &'a [u8], arities: &'a [u8], values: &'a [f64], ignored: &[u8]) -> Self {
        let n = syms.len();
        let mut offsets = Vec::with_capacity(n);
        let mut partner = vec![NONE; n];
        let mut open: Vec<u32> = Vec::new();
        let mut at = 0u32;
        for (j, (&s, &a)) in syms.iter().zip(arities).enumerate() {
            offsets.push(at);
            at += a as u32;
            match s {
                b'[' => open.push(j as u32),
                b']' => {
                    if let Some(o) = open.pop() {
                        partner[o as usize] = j as u32;
                        partner[j] = o;
                    }
                }
                _ => {}
            }
        }
        let mut ignore = [false; 256];
        for &s in ignored {
            ignore[s as usize] = true;
        }
        Nav {
            syms,
            arities,
            values,
            offsets,
            partner,
            ignore,
        }
    }

    #[inline]
    fn bind(&self, j: usize, m: &CtxModule, bound: &mut [f64]) {
        let off = self.offsets[j] as usize;
        let a = m.arity as usize;
        let f = m.first as usize;
        bound[f..f + a].copy_from_slice(&self.values[off..off + a]);
    }

    /// Does the left context `pattern` (nearest module last) match before
    /// module `i`? Binds the context's parameters into `bound`.
    pub fn left(&self, i: usize, pattern: &[CtxModule], bound: &mut [f64]) -> bool {
        let mut j = i;
        let mut k = pattern.len();
        while k > 0 {
            if j == 0 {
                return false;
            }
            j -= 1;
            let s = self.syms[j];
            match s {
                b']' => {
                    let p = self.partner[j];
                    if p == NONE {
                        return false;
                    }
                    j = p as usize;
                }
                b'[' => {}
                _ if self.ignore[s as usize] => {}
                _ => {
                    let m = &pattern[k - 1];
                    if s != m.symbol || self.arities[j] != m.arity {
                        return false;
                    }
                    self.bind(j, m, bound);
                    k -= 1;
                }
            }
        }
        true
    }

    /// Does the right context `pattern` match after module `i`? Binds its
    /// parameters into `bound`.
    pub fn right(&self, i: usize, pattern: &[RightItem], bound: &mut [f64]) -> bool {
        let n = self.syms.len();
        let mut j = i + 1;
        let mut entered: [u32; 64] = [0; 64];
        let mut depth = 0usize;
        for item in pattern {
            match item {
                RightItem::Open => loop {
                    if j >= n {
                        return false;
                    }
                    let s = self.syms[j];
                    if s == b'[' {
                        if depth == entered.len() {
                            return false;
                        }
                        entered[depth] = j as u32;
                        depth += 1;
                        j += 1;
                        break;
                    }
                    if s == b']' || !self.ignore[s as usize] {
                        return false;
                    }
                    j += 1;
                },
                RightItem::Close => {
                    depth -= 1;
                    let p = self.partner[entered[depth] as usize];
                    if p == NONE {
                        return false;
                    }
                    j = p as usize + 1;
                }
                RightItem::Module(m) => loop {
                    if j >= n {
                        return false;
                    }
                    let s = self.syms[j];
                    match s {
                        b'[' => {
                            let p = self.partner[j];
                            if p == NONE {
                                return false;
                            }
                            j = p as usize + 1;
                        }
                        b']' => return false,
                        _ if self.ignore[s as usize] => j += 1,
                        _ => {
                            if s != m.symbol || self.arities[j] != m.arity {
                                return false;
                            }
                            self.bind(j, m, bound);
                            j += 1;
                            break;
                        }
                    }
                },
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(symbol: u8) -> CtxModule {
        CtxModule {
            symbol,
            arity: 0,
            first: 0,
        }
    }

    fn nav<'a>(s: &'a [u8], ar: &'a [u8], ignore: &[u8]) -> Nav<'a> {
        Nav::new(s, ar, &[], ignore)
    }

    #[test]
    fn the_books_example_of_section_1_8() {
        // BC < S > G[H]M applies to S in ABC[DE][SG[HI[JK]L]MNO] (ABOP p. 32).
        let s = b"ABC[DE][SG[HI[JK]L]MNO]";
        let ar = vec![0u8; s.len()];
        let n = nav(s, &ar, &[]);
        let i = s.iter().position(|&c| c == b'S').unwrap();
        let mut b = [0.0; 8];
        assert!(n.left(i, &[m(b'B'), m(b'C')], &mut b));
        let right = [
            RightItem::Module(m(b'G')),
            RightItem::Open,
            RightItem::Module(m(b'H')),
            RightItem::Close,
            RightItem::Module(m(b'M')),
        ];
        assert!(n.right(i, &right, &mut b));
        assert!(
            !n.left(i, &[m(b'E')], &mut b),
            "sibling branches are skipped"
        );
        assert!(!n.right(i, &[RightItem::Module(m(b'H'))], &mut b));
    }

    #[test]
    fn the_right_context_ends_with_its_branch() {
        let s = b"A[B]C";
        let ar = vec![0u8; s.len()];
        let n = nav(s, &ar, &[]);
        let mut b = [0.0; 8];
        // B's branch ends at `]`: C is not its right context.
        assert!(!n.right(2, &[RightItem::Module(m(b'C'))], &mut b));
        // A's right context skips the branch.
        assert!(n.right(0, &[RightItem::Module(m(b'C'))], &mut b));
        // Or enters it.
        assert!(n.right(0, &[RightItem::Open, RightItem::Module(m(b'B'))], &mut b));
        // B's left context steps out of its branch.
        assert!(n.left(2, &[m(b'A')], &mut b));
        assert!(n.left(4, &[m(b'A')], &mut b));
    }

    #[test]
    fn ignored_symbols_are_skipped_and_parameters_bound() {
        let s = b"A+F[-B]C";
        let ar = [1u8, 0, 0, 0, 0, 0, 0, 2];
        let vals = [7.0, 1.0, 2.0];
        let n = Nav::new(s, &ar, &vals, b"+-F");
        let mut b = [0.0; 8];
        let c = CtxModule {
            symbol: b'C',
            arity: 2,
            first: 1,
        };
        assert!(n.right(0, &[RightItem::Module(c)], &mut b));
        assert_eq!(&b[1..3], &[1.0, 2.0]);
        let a = CtxModule {
            symbol: b'A',
            arity: 1,
            first: 3,
        };
        assert!(n.left(5, &[a], &mut b));
        assert_eq!(b[3], 7.0);
        // Arity must match.
        assert!(!n.left(5, &[m(b'A')], &mut b));
        // Unmatched brackets end the search instead of looping.
        let s = b"]A[B";
        let ar = vec![0u8; 4];
        let n = nav(s, &ar, &[]);
        assert!(!n.left(1, &[m(b'X')], &mut b));
        assert!(!n.right(1, &[RightItem::Module(m(b'B'))], &mut b));
    }
}
