//! The options of the mesh models, their limits and validation, and the
//! counting formula that sizes every output before the work starts.

use crate::skeleton::Skeleton;

/// Which bark model to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Model {
    /// One closed cylinder per branch, square leaves (the assignment's `drawTreeRough`).
    Rough,
    /// Continuous generalized cylinders along Hermite curves, triangle leaves.
    #[default]
    Hermite,
}

impl Model {
    /// The model's name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            Model::Rough => "rough",
            Model::Hermite => "hermite",
        }
    }
}

impl std::str::FromStr for Model {
    type Err = MeshError;
    fn from_str(s: &str) -> Result<Self, MeshError> {
        match s {
            "rough" => Ok(Model::Rough),
            "hermite" => Ok(Model::Hermite),
            _ => Err(MeshError::UnknownModel(s.to_string())),
        }
    }
}

/// How the continuous model joins a branch point's tubes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Junctions {
    /// Children start from their parent's last ring (the assignment's; closed,
    /// not a manifold at forks: siblings pass through each other).
    #[default]
    Shared,
    /// One hub per branch point welds parent and children into a closed,
    /// consistently oriented 2-manifold ([`super::welded`]).
    Welded,
}

impl Junctions {
    /// The name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            Junctions::Shared => "shared",
            Junctions::Welded => "welded",
        }
    }
}

/// Which leaves to make.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LeafKind {
    /// The model's own: squares on the rough model, triangles on the Hermite model.
    #[default]
    Auto,
    /// Equilateral triangles of side `alpha` (the continuous model's).
    Triangles,
    /// Squares of side `alpha` (the rough model's).
    Squares,
    /// Textured cards attached to their twig ([`super::cards`], [`CardOptions`]).
    Cards,
}

impl LeafKind {
    /// The kind's name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            LeafKind::Auto => "auto",
            LeafKind::Triangles => "triangles",
            LeafKind::Squares => "squares",
            LeafKind::Cards => "cards",
        }
    }

    /// The kind `model` makes: [`LeafKind::Auto`] resolved, the others as they are.
    pub fn resolve(self, model: Model) -> LeafKind {
        match (self, model) {
            (LeafKind::Auto, Model::Rough) => LeafKind::Squares,
            (LeafKind::Auto, Model::Hermite) => LeafKind::Triangles,
            (k, _) => k,
        }
    }
}

impl std::str::FromStr for LeafKind {
    type Err = MeshError;
    fn from_str(s: &str) -> Result<Self, MeshError> {
        [
            LeafKind::Auto,
            LeafKind::Triangles,
            LeafKind::Squares,
            LeafKind::Cards,
        ]
        .into_iter()
        .find(|k| k.name() == s)
        .ok_or_else(|| MeshError::UnknownLeafKind(s.to_string()))
    }
}

/// How leaf cards ([`LeafKind::Cards`]) are shaped and placed.
///
/// ```
/// use sylva::mesh::CardOptions;
/// let c = CardOptions::default().with_atlas(2, 2).with_crossed(true);
/// assert_eq!((c.divergence_deg, c.cols, c.rows, c.crossed), (137.5, 2, 2, true));
/// c.validate().unwrap();
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct CardOptions {
    /// Turn around the branch axis from one card to the next (phyllotaxis), degrees.
    pub divergence_deg: f32,
    /// Angle between the branch axis and a card's length before the tilt, degrees.
    pub angle_deg: f32,
    /// Card length, a multiple of the grammar's `alpha`.
    pub size: f32,
    /// Card width, a fraction of its length.
    pub width: f32,
    /// Each card's length varies by up to this fraction either way (seeded).
    pub size_jitter: f32,
    /// Each card's azimuth varies by up to this many degrees either way (seeded).
    pub turn_jitter_deg: f32,
    /// How far a card's length turns toward `light`: 0 none, 1 all the way.
    pub tilt: f32,
    /// The direction cards tilt toward and face (made unit; +Y, up, by default).
    pub light: glam::Vec3,
    /// Two crossed quads per card (needle clusters) instead of one.
    pub crossed: bool,
    /// Columns of the texture atlas's grid of equal cells.
    pub cols: u32,
    /// Rows of the texture atlas's grid.
    pub rows: u32,
}

impl Default for CardOptions {
    /// 137.5 degrees divergence, 50 degrees from the axis, length `alpha`, width 0.6,
    /// jitter 20 % and 15 degrees, tilt 0.4 toward +Y, single quads, a 1 x 1 atlas.
    fn default() -> Self {
        CardOptions {
            divergence_deg: 137.5,
            angle_deg: 50.0,
            size: 1.0,
            width: 0.6,
            size_jitter: 0.2,
            turn_jitter_deg: 15.0,
            tilt: 0.4,
            light: glam::Vec3::Y,
            crossed: false,
            cols: 1,
            rows: 1,
        }
    }
}

/// The most atlas columns or rows.
pub const MAX_ATLAS_CELLS: u32 = 64;
/// The most card `size` (a multiple of `alpha`) and `width`.
pub const MAX_CARD_SIZE: f32 = 1e3;

impl CardOptions {
    /// These options with divergence `deg` degrees.
    pub fn with_divergence(mut self, deg: f32) -> Self {
        self.divergence_deg = deg;
        self
    }
    /// These options with cards `deg` degrees from their branch's axis.
    pub fn with_angle(mut self, deg: f32) -> Self {
        self.angle_deg = deg;
        self
    }
    /// These options with cards `size` alpha long and `width` of that wide.
    pub fn with_size(mut self, size: f32, width: f32) -> Self {
        (self.size, self.width) = (size, width);
        self
    }
    /// These options with length jitter `size` (a fraction) and azimuth jitter `turn_deg`.
    pub fn with_jitter(mut self, size: f32, turn_deg: f32) -> Self {
        (self.size_jitter, self.turn_jitter_deg) = (size, turn_deg);
        self
    }
    /// These options with cards tilted by `tilt` (0..=1) toward `light`.
    pub fn with_tilt(mut self, tilt: f32, light: glam::Vec3) -> Self {
        (self.tilt, self.light) = (tilt, light);
        self
    }
    /// These options with crossed quads (needle clusters) or single ones.
    pub fn with_crossed(mut self, crossed: bool) -> Self {
        self.crossed = crossed;
        self
    }
    /// These options with an atlas of `cols x rows` cells.
    pub fn with_atlas(mut self, cols: u32, rows: u32) -> Self {
        (self.cols, self.rows) = (cols, rows);
        self
    }
    /// Quads per card.
    pub fn quads(&self) -> u64 {
        1 + self.crossed as u64
    }

    /// Checks every field against its range; errors name the field (`cards.<field>`).
    pub fn validate(&self) -> Result<(), MeshError> {
        let range = |name: &'static str, x: f32, lo: f32, hi: f32, open_lo: bool| {
            let ok = x.is_finite() && x <= hi && if open_lo { x > lo } else { x >= lo };
            let bracket = if open_lo { "(" } else { "[" };
            if ok {
                Ok(())
            } else {
                Err(invalid(
                    name,
                    x,
                    format!("must be a finite number in {bracket}{lo}, {hi}]"),
                ))
            }
        };
        range(
            "cards.divergence_deg",
            self.divergence_deg,
            0.0,
            360.0,
            false,
        )?;
        range("cards.angle_deg", self.angle_deg, 0.0, 180.0, false)?;
        range("cards.size", self.size, 0.0, MAX_CARD_SIZE, true)?;
        range("cards.width", self.width, 0.0, MAX_CARD_SIZE, true)?;
        range("cards.size_jitter", self.size_jitter, 0.0, 0.9, false)?;
        range(
            "cards.turn_jitter_deg",
            self.turn_jitter_deg,
            0.0,
            180.0,
            false,
        )?;
        range("cards.tilt", self.tilt, 0.0, 1.0, false)?;
        let l = self.light;
        if !(l.is_finite() && l.length() > 1e-6) {
            return Err(invalid(
                "cards.light",
                l,
                "must be a finite, non-zero vector",
            ));
        }
        for (name, n) in [("cards.cols", self.cols), ("cards.rows", self.rows)] {
            if !(1..=MAX_ATLAS_CELLS).contains(&n) {
                return Err(invalid(
                    name,
                    n,
                    format!("must be in 1..={MAX_ATLAS_CELLS}"),
                ));
            }
        }
        Ok(())
    }
}

/// The most `length_divisions`.
pub const MAX_LENGTH_DIVISIONS: u32 = 256;
/// The most `radial_divisions`.
pub const MAX_RADIAL_DIVISIONS: u32 = 256;
/// The most `leaves_density` (leaves per branch).
pub const MAX_LEAVES_DENSITY: u32 = 1000;
/// The most `leaves_cutoff` (a multiple of `alpha`).
pub const MAX_LEAVES_CUTOFF: f32 = 1e6;
/// The default most vertices of the two meshes together (about 7 GB of mesh).
pub const DEFAULT_MAX_VERTICES: u64 = 100_000_000;

/// Bytes per mesh vertex: position, normal, uv, tangent, two joints and two weights.
pub const VERTEX_BYTES: u64 = (2 * std::mem::size_of::<glam::Vec3>()
    + std::mem::size_of::<glam::Vec2>()
    + std::mem::size_of::<glam::Vec4>()
    + std::mem::size_of::<[u32; 2]>()
    + std::mem::size_of::<[f32; 2]>()) as u64;
/// Bytes per mesh triangle: three u32 indices.
pub const TRIANGLE_BYTES: u64 = 3 * std::mem::size_of::<u32>() as u64;
/// Bytes per vertex the meshers hold beyond their output, at most (the
/// Hermite rings and frames of the branches being filled).
pub const SCRATCH_BYTES_PER_VERTEX: u64 = 1;

/// How to dress a skeleton in meshes.
///
/// Built from [`MeshOptions::new`] (the assignment's settings) and adjusted
/// with the `with_*` methods; the fields stay public to read and to set.
///
/// ```
/// use sylva::mesh::{MeshOptions, Model};
/// let opts = MeshOptions::new().with_model(Model::Rough).with_radial_divisions(8).with_seed(3);
/// assert_eq!((opts.model, opts.radial_divisions, opts.length_divisions), (Model::Rough, 8, 4));
/// opts.validate().unwrap();
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct MeshOptions {
    /// Bark model.
    pub model: Model,
    /// Hermite samples per branch after the first (`L`): rings at t = 0, 1/L, ..., 1.
    pub length_divisions: u32,
    /// Points per ring (`R`).
    pub radial_divisions: u32,
    /// Branches with `a0 < alpha * leaves_cutoff` carry leaves.
    pub leaves_cutoff: f32,
    /// Leaves per leafy branch.
    pub leaves_density: u32,
    /// Seed of the leaves' positions and rotations.
    pub seed: u64,
    /// Limit on the vertices of bark and leaves together, checked before the work.
    pub max_vertices: u64,
    /// How the Hermite model joins branch points (the rough model ignores it).
    pub junctions: Junctions,
    /// Radii below this are raised to it before meshing (0: radii as grown).
    pub min_radius: f32,
    /// Which leaves: the model's own ([`LeafKind::Auto`]), triangles, squares or cards.
    pub leaves: LeafKind,
    /// The cards' shape and placement (used with [`LeafKind::Cards`]).
    pub cards: CardOptions,
}

impl Default for MeshOptions {
    /// The assignment's settings: Hermite, L = 4, R = 5, cutoff 0.1, density 10,
    /// seed 0, shared junctions, radii as grown, the model's own leaves.
    fn default() -> Self {
        MeshOptions {
            model: Model::Hermite,
            length_divisions: 4,
            radial_divisions: 5,
            leaves_cutoff: 0.1,
            leaves_density: 10,
            seed: 0,
            max_vertices: DEFAULT_MAX_VERTICES,
            junctions: Junctions::Shared,
            min_radius: 0.0,
            leaves: LeafKind::Auto,
            cards: CardOptions::default(),
        }
    }
}

/// Why a mesh could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// An option out of its range.
    #[error("{option} = {value}: {reason}")]
    InvalidOption {
        /// The option's name.
        option: &'static str,
        /// Its value, as given.
        value: String,
        /// What it must be.
        reason: String,
    },
    /// A model name that is not `rough` or `hermite`.
    #[error("unknown mesh model `{0}` (known: rough, hermite)")]
    UnknownModel(String),
    /// A leaf kind that is not `auto`, `triangles`, `squares` or `cards`.
    #[error("unknown leaf kind `{0}` (known: auto, triangles, squares, cards)")]
    UnknownLeafKind(String),
    /// A node with a non-finite or negative coordinate or radius.
    #[error("skeleton node {node}: {what} is {value} (must be finite{})", if *.negative { " and >= 0" } else { "" })]
    BadNode {
        /// Its id.
        node: u32,
        /// Which field.
        what: &'static str,
        /// Its value.
        value: String,
        /// Whether negative values are also refused.
        negative: bool,
    },
    /// The output would exceed `max_vertices`.
    #[error("the meshes would have {count} vertices, over max_vertices = {limit}")]
    TooLarge {
        /// Vertices the options ask for.
        count: u64,
        /// The limit in force.
        limit: u64,
    },
}

fn invalid(option: &'static str, value: impl ToString, reason: impl Into<String>) -> MeshError {
    MeshError::InvalidOption {
        option,
        value: value.to_string(),
        reason: reason.into(),
    }
}

impl MeshOptions {
    /// The assignment's settings ([`MeshOptions::default`]).
    pub fn new() -> Self {
        Self::default()
    }
    /// These options with bark model `model`.
    pub fn with_model(mut self, model: Model) -> Self {
        self.model = model;
        self
    }
    /// These options with `l` Hermite samples per branch after the first.
    pub fn with_length_divisions(mut self, l: u32) -> Self {
        self.length_divisions = l;
        self
    }
    /// These options with `r` points per ring (sides per cylinder).
    pub fn with_radial_divisions(mut self, r: u32) -> Self {
        self.radial_divisions = r;
        self
    }
    /// These options with leaves on branches thinner than `alpha * cutoff` at their start.
    pub fn with_leaves_cutoff(mut self, cutoff: f32) -> Self {
        self.leaves_cutoff = cutoff;
        self
    }
    /// These options with `density` leaves per leafy branch (0: no leaves).
    pub fn with_leaves_density(mut self, density: u32) -> Self {
        self.leaves_density = density;
        self
    }
    /// These options with the leaves placed by `seed`.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
    /// These options with a limit of `n` vertices (bark and leaves together).
    pub fn with_max_vertices(mut self, n: u64) -> Self {
        self.max_vertices = n;
        self
    }

    /// With junctions `j` (Hermite only).
    pub fn with_junctions(mut self, j: Junctions) -> Self {
        self.junctions = j;
        self
    }

    /// With radii raised to at least `r` before meshing.
    pub fn with_min_radius(mut self, r: f32) -> Self {
        self.min_radius = r;
        self
    }

    /// With leaves of kind `kind`.
    pub fn with_leaves(mut self, kind: LeafKind) -> Self {
        self.leaves = kind;
        self
    }

    /// With cards shaped and placed by `cards` (used with [`LeafKind::Cards`]).
    pub fn with_cards(mut self, cards: CardOptions) -> Self {
        self.cards = cards;
        self
    }

    /// Checks every option against its range; errors name the option.
    pub fn validate(&self) -> Result<(), MeshError> {
        self.cards.validate()?;
        let l = self.length_divisions;
        if !(1..=MAX_LENGTH_DIVISIONS).contains(&l) {
            return Err(invalid(
                "length_divisions",
                l,
                format!("must be in 1..={MAX_LENGTH_DIVISIONS}"),
            ));
        }
        let r = self.radial_divisions;
        if !(3..=MAX_RADIAL_DIVISIONS).contains(&r) {
            return Err(invalid(
                "radial_divisions",
                r,
                format!("must be in 3..={MAX_RADIAL_DIVISIONS}"),
            ));
        }
        let c = self.leaves_cutoff;
        if !(c.is_finite() && (0.0..=MAX_LEAVES_CUTOFF).contains(&c)) {
            return Err(invalid(
                "leaves_cutoff",
                c,
                format!("must be a finite number in 0..={MAX_LEAVES_CUTOFF}"),
            ));
        }
        let d = self.leaves_density;
        if d > MAX_LEAVES_DENSITY {
            return Err(invalid(
                "leaves_density",
                d,
                format!("must be in 0..={MAX_LEAVES_DENSITY}"),
            ));
        }
        let m = self.min_radius;
        if !(m.is_finite() && m >= 0.0) {
            return Err(invalid("min_radius", m, "must be a finite number >= 0"));
        }
        if self.max_vertices > u32::MAX as u64 {
            return Err(invalid(
                "max_vertices",
                self.max_vertices,
                format!("must be at most {} (u32 indices)", u32::MAX),
            ));
        }
        Ok(())
    }
}

/// Vertex and triangle counts of a tree's meshes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Counts {
    /// Bark vertices.
    pub bark_vertices: u64,
    /// Bark triangles.
    pub bark_triangles: u64,
    /// Leaf vertices.
    pub leaf_vertices: u64,
    /// Leaf triangles.
    pub leaf_triangles: u64,
    /// Branches carrying leaves.
    pub leafy_branches: u64,
}

/// Shape facts of a skeleton that the counting formula needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Topology {
    /// Nodes.
    pub nodes: u64,
    /// Nodes without a parent.
    pub roots: u64,
    /// Nodes without children.
    pub terminals: u64,
}

impl Topology {
    /// Counts nodes, roots and terminals.
    pub fn of(sk: &Skeleton) -> Topology {
        let mut t = Topology {
            nodes: sk.len() as u64,
            ..Topology::default()
        };
        for n in &sk.nodes {
            t.roots += n.parent.is_none() as u64;
            t.terminals += n.children.is_empty() as u64;
        }
        t
    }
}

/// Number of branches with `a0 < alpha * cutoff` (those that carry leaves).
pub fn leafy_branches(sk: &Skeleton, alpha: f32, cutoff: f32) -> u64 {
    let limit = alpha * cutoff;
    sk.nodes.iter().filter(|n| n.a0 < limit).count() as u64
}

impl Counts {
    /// Vertices of bark and leaves together.
    pub fn vertices(&self) -> u64 {
        self.bark_vertices.saturating_add(self.leaf_vertices)
    }

    /// Triangles of bark and leaves together.
    pub fn triangles(&self) -> u64 {
        self.bark_triangles.saturating_add(self.leaf_triangles)
    }

    /// The bytes the meshes of these counts hold ([`VERTEX_BYTES`] per
    /// vertex, [`TRIANGLE_BYTES`] per triangle) with the meshers' scratch.
    pub fn bytes(&self) -> u64 {
        let per_vertex = VERTEX_BYTES + SCRATCH_BYTES_PER_VERTEX;
        self.vertices()
            .saturating_mul(per_vertex)
            .saturating_add(self.triangles().saturating_mul(TRIANGLE_BYTES))
    }

    /// The counting formula. With `n` nodes, `r` roots, `c` terminal nodes,
    /// `R` radial and `L` length divisions, `f` leafy branches and density `d`:
    ///
    /// - Hermite bark (shared junctions): `(R + 1) (r + n L) + (r + c)`
    ///   vertices (the rings with their seam column, one centre per cap),
    ///   `2 R L n + R (r + c)` triangles (quads, one fan per cap).
    /// - Rough bark: `(2 R + 4) n` vertices (two rings of `R + 1`, two cap
    ///   centres), `4 R n` triangles.
    /// - Leaves: `f d` leaves; triangles 3 vertices / 1 triangle each,
    ///   squares 4 / 2, cards 4 / 2 per quad (two quads when crossed).
    pub fn formula(t: Topology, opts: &MeshOptions, leafy_branches: u64) -> Counts {
        let (n, r, c) = (t.nodes, t.roots, t.terminals);
        let (rd, ld) = (opts.radial_divisions as u64, opts.length_divisions as u64);
        let leaves = leafy_branches * opts.leaves_density as u64;
        let (per_v, per_t) = match opts.leaves.resolve(opts.model) {
            LeafKind::Squares => (4, 2),
            LeafKind::Cards => {
                let q = opts.cards.quads();
                (
                    super::cards::QUAD_VERTICES as u64 * q,
                    super::cards::QUAD_TRIANGLES as u64 * q,
                )
            }
            LeafKind::Triangles | LeafKind::Auto => (3, 1),
        };
        let (bark_vertices, bark_triangles) = match opts.model {
            Model::Hermite => (
                (rd + 1) * (r + n * ld) + r + c,
                2 * rd * ld * n + rd * (r + c),
            ),
            Model::Rough => ((2 * rd + 4) * n, 4 * rd * n),
        };
        Counts {
            bark_vertices,
            bark_triangles,
            leaf_vertices: per_v * leaves,
            leaf_triangles: per_t * leaves,
            leafy_branches,
        }
    }

    /// The counts of `sk` dressed with `opts` (leaf size and cutoff scale
    /// `alpha`), its polygons (ABOP `{ . }`) included in the leaves. Welded
    /// bark is counted from its plan ([`super::welded::counts`]), which
    /// depends on the skeleton's shape and radii (after `min_radius`), not
    /// only on its topology.
    pub fn of(sk: &Skeleton, alpha: f32, opts: &MeshOptions) -> Counts {
        let mut c = Counts::formula(
            Topology::of(sk),
            opts,
            leafy_branches(sk, alpha, opts.leaves_cutoff),
        );
        let (v, t) = super::leaves::polygon_counts(sk);
        c.leaf_vertices += v;
        c.leaf_triangles += t;
        if opts.model == Model::Hermite && opts.junctions == Junctions::Welded {
            // Its hubs depend on the radii, so on the thickening too (a
            // thickened skeleton stays the same when thickened again).
            let thick;
            let sk = if opts.min_radius > 0.0 {
                thick = super::with_min_radius(sk, opts.min_radius);
                &thick
            } else {
                sk
            };
            let (v, t, _) = super::welded::counts(sk, opts.length_divisions, opts.radial_divisions);
            (c.bark_vertices, c.bark_triangles) = (v, t);
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_errors_name_the_option() {
        MeshOptions::default().validate().unwrap();
        let bad = |f: fn(&mut MeshOptions), name: &str| {
            let mut o = MeshOptions::default();
            f(&mut o);
            let e = o.validate().unwrap_err().to_string();
            assert!(e.starts_with(name), "{e}");
        };
        bad(|o| o.radial_divisions = 2, "radial_divisions = 2");
        bad(|o| o.radial_divisions = 100_000, "radial_divisions");
        bad(|o| o.length_divisions = 0, "length_divisions = 0");
        bad(|o| o.length_divisions = 1000, "length_divisions");
        bad(|o| o.leaves_cutoff = f32::NAN, "leaves_cutoff = NaN");
        bad(|o| o.leaves_cutoff = -0.5, "leaves_cutoff = -0.5");
        bad(|o| o.leaves_cutoff = f32::INFINITY, "leaves_cutoff = inf");
        bad(|o| o.leaves_density = 5000, "leaves_density = 5000");
        bad(|o| o.max_vertices = u64::MAX, "max_vertices");
        bad(
            |o| o.cards.divergence_deg = f32::NAN,
            "cards.divergence_deg = NaN",
        );
        bad(|o| o.cards.size = 0.0, "cards.size = 0");
        bad(|o| o.cards.tilt = 1.5, "cards.tilt = 1.5");
        bad(|o| o.cards.light = glam::Vec3::ZERO, "cards.light");
        bad(|o| o.cards.cols = 0, "cards.cols = 0");
        bad(|o| o.cards.rows = 65, "cards.rows = 65");
        assert_eq!("cards".parse::<LeafKind>().unwrap(), LeafKind::Cards);
        assert!("fronds".parse::<LeafKind>().is_err());
        assert_eq!(LeafKind::Auto.resolve(Model::Rough), LeafKind::Squares);
        assert_eq!(LeafKind::Auto.resolve(Model::Hermite), LeafKind::Triangles);
        assert_eq!("rough".parse::<Model>().unwrap(), Model::Rough);
        assert!("smooth"
            .parse::<Model>()
            .unwrap_err()
            .to_string()
            .contains("smooth"));
    }
}
