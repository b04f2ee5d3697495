//! A grammar's optional say in how its tree is dressed: the keys `leaves:`
//! (`cards`, `triangles`, `squares`), `bark:` (a [`BarkStyle`]), `leaf:`
//! (a [`LeafForm`]), and how many leaves of what size: `leaves_density:`
//! (leaves per leafy branch), `leaves_cutoff:` (branches thinner than
//! `alpha` times it carry leaves) and `leaf_size:` (a card's length in
//! `alpha`s), read by all three grammar formats. Callers' choices (the
//! CLI's flags) override them; [`Look::dress`] applies them to mesh options.

use crate::mesh::options::{MAX_CARD_SIZE, MAX_LEAVES_CUTOFF, MAX_LEAVES_DENSITY};
use crate::mesh::{LeafKind, MeshOptions};
use crate::texture::{BarkStyle, LeafForm};

/// The leaves and textures a grammar asks for; `None`: it does not say.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Look {
    /// `leaves:`: the leaf kind (never [`LeafKind::Auto`]).
    pub leaves: Option<LeafKind>,
    /// `bark:`: the bark texture's style.
    pub bark: Option<BarkStyle>,
    /// `leaf:`: the leaf atlas's form.
    pub leaf: Option<LeafForm>,
    /// `leaves_density:`: leaves per leafy branch.
    pub leaves_density: Option<u32>,
    /// `leaves_cutoff:`: branches with `a0 < alpha * cutoff` carry leaves.
    pub leaves_cutoff: Option<f32>,
    /// `leaf_size:`: a leaf card's length, a multiple of `alpha`.
    pub leaf_size: Option<f32>,
}

/// The leaf kinds a `leaves:` key may name.
const LEAF_KINDS: [LeafKind; 3] = [LeafKind::Cards, LeafKind::Triangles, LeafKind::Squares];

impl Look {
    /// The keys, as grammar files spell them.
    pub const KEYS: [&'static str; 6] = [
        "leaves",
        "bark",
        "leaf",
        "leaves_density",
        "leaves_cutoff",
        "leaf_size",
    ];

    /// The keys whose values are numbers.
    pub const NUMBER_KEYS: [&'static str; 3] = ["leaves_density", "leaves_cutoff", "leaf_size"];

    /// Whether `key` is one of [`Look::KEYS`].
    pub fn is_key(key: &str) -> bool {
        Look::KEYS.contains(&key)
    }

    /// Whether the grammar asks for textures: leaf cards, a bark style or a leaf form.
    pub fn wants_textures(&self) -> bool {
        self.leaves == Some(LeafKind::Cards) || self.bark.is_some() || self.leaf.is_some()
    }

    /// Sets `key` (one of [`Look::KEYS`]) to `value`; the error names the
    /// key and lists what it takes.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        let unknown = |choices: String| {
            format!(
                "`{key}`: `{}` is not one of {choices}",
                super::expr::excerpt(value)
            )
        };
        let list = |names: &[&str]| names.join(", ");
        match key {
            "leaves" => {
                let kind = LEAF_KINDS
                    .into_iter()
                    .find(|k| k.name() == value)
                    .ok_or_else(|| unknown(list(&LEAF_KINDS.map(LeafKind::name))))?;
                self.leaves = Some(kind);
            }
            "bark" => {
                let style = value
                    .parse()
                    .map_err(|_| unknown(list(&BarkStyle::ALL.map(BarkStyle::name))))?;
                self.bark = Some(style);
            }
            "leaf" => {
                let form = value
                    .parse()
                    .map_err(|_| unknown(list(&LeafForm::ALL.map(LeafForm::name))))?;
                self.leaf = Some(form);
            }
            "leaves_density" => {
                let n = value
                    .trim()
                    .parse::<u32>()
                    .ok()
                    .filter(|n| *n <= MAX_LEAVES_DENSITY)
                    .ok_or_else(|| {
                        format!(
                            "`{key}`: `{}` is not a whole number in 0..={MAX_LEAVES_DENSITY}",
                            super::expr::excerpt(value)
                        )
                    })?;
                self.leaves_density = Some(n);
            }
            "leaves_cutoff" => {
                self.leaves_cutoff = Some(number(key, value, 0.0, MAX_LEAVES_CUTOFF, true)?);
            }
            "leaf_size" => self.leaf_size = Some(number(key, value, 0.0, MAX_CARD_SIZE, false)?),
            _ => return Err(format!("`{key}` is not one of {}", Look::KEYS.join(", "))),
        }
        Ok(())
    }

    /// `opts` with the leaf density, cutoff and card size this grammar asks
    /// for (the keys it does not give leave `opts` as it is).
    pub fn dress(&self, mut opts: MeshOptions) -> MeshOptions {
        if let Some(n) = self.leaves_density {
            opts.leaves_density = n;
        }
        if let Some(c) = self.leaves_cutoff {
            opts.leaves_cutoff = c;
        }
        if let Some(size) = self.leaf_size {
            opts.cards = opts.cards.with_size(size, opts.cards.width);
        }
        opts
    }
}

/// `value` as a finite number from `lo` (included when `with_lo`) to `hi`,
/// or an error naming `key` and the range.
fn number(key: &str, value: &str, lo: f32, hi: f32, with_lo: bool) -> Result<f32, String> {
    let x: Option<f32> = value.trim().parse().ok();
    x.filter(|x| x.is_finite() && *x <= hi && (*x > lo || (with_lo && *x == lo)))
        .ok_or_else(|| {
            let range = if with_lo {
                format!("{lo}..={hi}")
            } else {
                format!("above {lo}, at most {hi}")
            };
            format!(
                "`{key}`: `{}` is not a number {range}",
                super::expr::excerpt(value)
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_take_their_names_and_refuse_others_listing_the_choices() {
        let mut l = Look::default();
        assert!(!l.wants_textures());
        l.set("leaves", "triangles").unwrap();
        assert!(!l.wants_textures());
        l.set("leaves", "cards").unwrap();
        l.set("bark", "plated").unwrap();
        l.set("leaf", "needles").unwrap();
        l.set("leaves_density", "16").unwrap();
        l.set("leaves_cutoff", "0.5").unwrap();
        l.set("leaf_size", " 4.5").unwrap();
        assert_eq!(
            l,
            Look {
                leaves: Some(LeafKind::Cards),
                bark: Some(BarkStyle::Plated),
                leaf: Some(LeafForm::Needles),
                leaves_density: Some(16),
                leaves_cutoff: Some(0.5),
                leaf_size: Some(4.5),
            }
        );
        let opts = l.dress(MeshOptions::new());
        assert_eq!(
            (opts.leaves_density, opts.leaves_cutoff, opts.cards.size),
            (16, 0.5, 4.5)
        );
        assert_eq!(
            Look::default().dress(MeshOptions::new()),
            MeshOptions::new(),
            "keys left out change nothing"
        );
        assert!(l.wants_textures());
        for (key, value, want) in [
            (
                "leaves",
                "auto",
                "`leaves`: `auto` is not one of cards, triangles, squares",
            ),
            (
                "bark",
                "rough",
                "`bark`: `rough` is not one of smooth, furrowed, plated",
            ),
            (
                "leaf",
                "Ovate",
                "`leaf`: `Ovate` is not one of ovate, lobed, needles",
            ),
            (
                "leaves_density",
                "-3",
                "`leaves_density`: `-3` is not a whole number in 0..=1000",
            ),
            (
                "leaves_cutoff",
                "NaN",
                "`leaves_cutoff`: `NaN` is not a number 0..=1000000",
            ),
            (
                "leaf_size",
                "0",
                "`leaf_size`: `0` is not a number above 0, at most 1000",
            ),
            (
                "leaf_size",
                "big",
                "`leaf_size`: `big` is not a number above 0, at most 1000",
            ),
        ] {
            assert_eq!(l.set(key, value).unwrap_err(), want);
        }
        let bark_only = Look {
            bark: Some(BarkStyle::Smooth),
            ..Look::default()
        };
        assert!(bark_only.wants_textures());
    }
}
