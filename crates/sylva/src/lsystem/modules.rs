//! Parametric strings: each module is a symbol byte with 0 to
//! [`MAX_PARAMS`] real parameters, kept in three flat arrays (symbols,
//! arities, parameter values in order), so a run of modules is copied with
//! three block copies and nothing is allocated per module.

use std::fmt;

/// The most parameters one module may have.
pub const MAX_PARAMS: usize = 8;

/// The parameters of a parametric string: the arity of every module and all
/// their values, in order (module `i`'s values follow those of modules `< i`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Params {
    /// Number of parameters of each module.
    pub arities: Vec<u8>,
    /// The values, module after module.
    pub values: Vec<f64>,
}

impl Params {
    /// Bytes the string takes: one per symbol, one per arity, eight per value.
    pub fn bytes_of(modules: u64, values: u64) -> u64 {
        modules
            .saturating_mul(2)
            .saturating_add(values.saturating_mul(8))
    }

    /// Iterates `(symbol, parameters)` over `symbols` with these parameters.
    pub fn modules<'a>(&'a self, symbols: &'a [u8]) -> impl Iterator<Item = (u8, &'a [f64])> + 'a {
        let mut at = 0usize;
        symbols.iter().zip(&self.arities).map(move |(&s, &a)| {
            let v = &self.values[at..at + a as usize];
            at += a as usize;
            (s, v)
        })
    }
}

/// A parametric string shown as the book writes it: `F(1,0.5)[+A(2)]`.
pub struct Text<'a> {
    /// The symbols.
    pub symbols: &'a [u8],
    /// Their parameters.
    pub params: &'a Params,
}

impl fmt::Display for Text<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (s, v) in self.params.modules(self.symbols) {
            write!(f, "{}", s as char)?;
            if !v.is_empty() {
                write!(f, "(")?;
                for (k, x) in v.iter().enumerate() {
                    if k > 0 {
                        write!(f, ",")?;
                    }
                    write!(f, "{x}")?;
                }
                write!(f, ")")?;
            }
        }
        Ok(())
    }
}

/// One module shown as text, for messages (`A(0.5,2)`).
pub fn module_text(symbol: u8, values: &[f64]) -> String {
    let params = Params {
        arities: vec![values.len() as u8],
        values: values.to_vec(),
    };
    Text {
        symbols: &[symbol],
        params: &params,
    }
    .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modules_print_as_the_book_writes_them() {
        let p = Params {
            arities: vec![2, 0, 1, 0],
            values: vec![1.0, 0.5, 45.0],
        };
        let t = Text {
            symbols: b"F[+]",
            params: &p,
        };
        assert_eq!(t.to_string(), "F(1,0.5)[+(45)]");
        assert_eq!(module_text(b'A', &[2.0, -1.5]), "A(2,-1.5)");
        assert_eq!(Params::bytes_of(4, 3), 32);
    }
}
