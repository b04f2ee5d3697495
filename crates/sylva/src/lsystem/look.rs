//! A grammar's optional say in how its tree is dressed: the keys `leaves:`
//! (`cards`, `triangles`, `squares`), `bark:` (a [`BarkStyle`]) and `leaf:`
//! (a [`LeafForm`]), read by all three grammar formats. Callers' choices
//! (the CLI's flags) override them.

use crate::mesh::LeafKind;
use crate::texture::{BarkStyle, LeafForm};

/// The leaves and textures a grammar asks for; `None`: it does not say.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Look {
    /// `leaves:`: the leaf kind (never [`LeafKind::Auto`]).
    pub leaves: Option<LeafKind>,
    /// `bark:`: the bark texture's style.
    pub bark: Option<BarkStyle>,
    /// `leaf:`: the leaf atlas's form.
    pub leaf: Option<LeafForm>,
}

/// The leaf kinds a `leaves:` key may name.
const LEAF_KINDS: [LeafKind; 3] = [LeafKind::Cards, LeafKind::Triangles, LeafKind::Squares];

impl Look {
    /// The keys, as grammar files spell them.
    pub const KEYS: [&'static str; 3] = ["leaves", "bark", "leaf"];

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
            _ => return Err(format!("`{key}` is not one of {}", Look::KEYS.join(", "))),
        }
        Ok(())
    }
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
        assert_eq!(
            l,
            Look {
                leaves: Some(LeafKind::Cards),
                bark: Some(BarkStyle::Plated),
                leaf: Some(LeafForm::Needles),
            }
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
