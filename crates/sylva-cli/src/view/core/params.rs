//! What the viewer shows, as plain data: the grammar's source and text, the
//! parameters of every stage (rewriting mode, simplification, model, mesh,
//! leaves) and of the wind. The grammar's own parameters (iterations,
//! theta, alpha, decay) live only in its text ([`super::text`]), so the
//! editor, the fields and the tree cannot disagree. The side panel edits a
//! [`Params`]; the worker turns a snapshot of it into a tree; settings
//! persist it as JSON.

use super::text::{self, Format, Key};
use crate::args::TextureArgs;

/// The most leaves per branch the panel offers.
pub const MAX_VIEW_LEAVES_DENSITY: u32 = 100;
/// The largest leaves cutoff the panel offers.
pub const MAX_VIEW_LEAVES_CUTOFF: f32 = 10.0;
use serde::{Deserialize, Serialize};
use sylva::lsystem::{self, Grammar};
use sylva::mesh;
use sylva::scene::{SceneId, SceneSpec, View};
use sylva::sim::{SimParams, WindModel};

/// How the tree is shown: the assignment's five pictures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ViewModel {
    /// The skeleton as white lines (A1, A2, D1).
    Skeleton,
    /// End points before and after simplification (B1).
    Simplification,
    /// Rough cylinders and square leaves (B2).
    Rough,
    /// Hermite sections: centre lines, rings, frames (C1).
    Segments,
    /// Continuous generalized cylinders and triangle leaves (C2, D2).
    #[default]
    Hermite,
}

impl ViewModel {
    /// All models, in menu order.
    pub const ALL: [ViewModel; 5] = [
        ViewModel::Skeleton,
        ViewModel::Simplification,
        ViewModel::Rough,
        ViewModel::Segments,
        ViewModel::Hermite,
    ];
    /// Its name in the menu.
    pub fn label(self) -> &'static str {
        match self {
            ViewModel::Skeleton => "skeleton",
            ViewModel::Simplification => "simplification",
            ViewModel::Rough => "rough",
            ViewModel::Segments => "segments",
            ViewModel::Hermite => "hermite",
        }
    }
    /// Parses a label.
    pub fn parse(s: &str) -> Option<ViewModel> {
        ViewModel::ALL.into_iter().find(|m| m.label() == s)
    }
    /// How a scene shows it.
    pub fn view(self) -> View {
        match self {
            ViewModel::Skeleton => View::Skeleton,
            ViewModel::Simplification => View::Simplification,
            ViewModel::Segments => View::Segments,
            ViewModel::Rough | ViewModel::Hermite => View::Mesh,
        }
    }
    /// The mesh model of the mesh views.
    pub fn mesh_model(self) -> Option<mesh::Model> {
        match self {
            ViewModel::Rough => Some(mesh::Model::Rough),
            ViewModel::Hermite => Some(mesh::Model::Hermite),
            _ => None,
        }
    }
    /// The model a scene shows.
    pub fn of_scene(spec: &SceneSpec) -> ViewModel {
        match (spec.view, spec.mesh.model) {
            (View::Skeleton, _) => ViewModel::Skeleton,
            (View::Simplification, _) => ViewModel::Simplification,
            (View::Segments, _) => ViewModel::Segments,
            (View::Mesh, mesh::Model::Rough) => ViewModel::Rough,
            (View::Mesh, mesh::Model::Hermite) => ViewModel::Hermite,
        }
    }
    /// Lit meshes in the world (rough, hermite) rather than lines on black.
    pub fn has_mesh(self) -> bool {
        matches!(self, ViewModel::Rough | ViewModel::Hermite)
    }
    /// Does it use the length divisions (Hermite bark and sections)?
    pub fn uses_length_divisions(self) -> bool {
        matches!(self, ViewModel::Segments | ViewModel::Hermite)
    }
    /// Does it use the radial divisions (rings, cylinder sides)?
    pub fn uses_radial_divisions(self) -> bool {
        matches!(
            self,
            ViewModel::Segments | ViewModel::Rough | ViewModel::Hermite
        )
    }
    /// Can the wind move it (the debug views of simplification and sections stay still).
    pub fn animatable(self) -> bool {
        matches!(
            self,
            ViewModel::Skeleton | ViewModel::Rough | ViewModel::Hermite
        )
    }
}

/// Where the grammar text came from.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "name", rename_all = "lowercase")]
pub enum Source {
    /// A built-in preset.
    Preset(String),
    /// A file (`.lsys`, or `.json` with an optional preset name after `:`).
    File(String),
}

impl Source {
    /// Its name for titles and errors.
    pub fn label(&self) -> String {
        match self {
            Source::Preset(n) => n.clone(),
            Source::File(p) => p.clone(),
        }
    }
    /// For a JSON file: the file path and the preset picked in it.
    pub fn json_parts(&self) -> Option<(&str, Option<&str>)> {
        let Source::File(p) = self else { return None };
        if p.ends_with(".json") {
            return Some((p, None));
        }
        match p.rsplit_once(':') {
            Some((f, n)) if f.ends_with(".json") => Some((f, Some(n))),
            _ => None,
        }
    }
    /// The path of the file to read (without a `:NAME` suffix).
    pub fn path(&self) -> Option<&str> {
        match self {
            Source::Preset(_) => None,
            Source::File(p) => Some(self.json_parts().map_or(p.as_str(), |(f, _)| f)),
        }
    }
}

/// The wind and time controls.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Wind {
    /// Which model moves the tree (the scene's: tp3 for D1 and D2, physical
    /// elsewhere).
    pub model: WindModel,
    /// physical: mean wind speed, m/s.
    pub speed: f64,
    /// physical: gusts on (a steady mean wind when off).
    pub gusts: bool,
    /// tp3: factor on the wind's strength (1: the assignment's).
    pub strength: f64,
    /// Turn of the wind about +Y, degrees.
    pub direction_degrees: f64,
    /// Factor on gravity.
    pub gravity: f64,
    /// tp3: restitution factor.
    pub stiffness: f64,
    /// tp3: velocity kept per step.
    pub damping: f64,
    /// Simulated seconds per wall-clock second.
    pub time_scale: f64,
    /// Is the wind blowing (time running)?
    pub playing: bool,
}

impl Default for Wind {
    fn default() -> Self {
        Wind::of(&SimParams::physical())
    }
}

impl Wind {
    /// The controls set to `s` (paused, time at its pace).
    pub fn of(s: &SimParams) -> Wind {
        Wind {
            model: s.model,
            speed: s.wind_speed,
            gusts: s.gusts,
            strength: s.wind_scale,
            direction_degrees: s.wind_direction.to_degrees(),
            gravity: s.gravity_scale,
            stiffness: s.stiffness,
            damping: s.damping,
            time_scale: 1.0,
            playing: false,
        }
    }

    /// The simulation's parameters.
    pub fn sim_params(&self) -> SimParams {
        let mut p = SimParams::physical().with_model(self.model);
        p.wind_speed = self.speed;
        p.gusts = self.gusts;
        p.wind_scale = self.strength;
        p.wind_direction = self.direction_degrees.to_radians();
        p.gravity_scale = self.gravity;
        p.stiffness = self.stiffness;
        p.damping = self.damping;
        p
    }
}

/// Everything that decides the tree on screen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Params {
    /// The scene whose layout is used (A2's ten trees), if one was picked and not left.
    pub scene: Option<String>,
    /// Where the grammar came from.
    pub source: Source,
    /// The grammar text (edited in the editor): its iterations, theta,
    /// alpha and decay are the tree's.
    pub text: String,
    /// Seed of the stochastic rules and of the leaves.
    pub seed: u64,
    /// Use the stochastic rules.
    pub stochastic: bool,
    /// Merge straight runs of branches.
    pub simplify: bool,
    /// The simplification's angle threshold, radians.
    pub threshold: f32,
    /// How the tree is shown.
    pub model: ViewModel,
    /// Hermite samples per branch.
    pub length_divisions: u32,
    /// Points per ring / cylinder sides.
    pub radial_divisions: u32,
    /// Leaves grow on branches with `a0 < alpha * cutoff`.
    pub leaves_cutoff: f32,
    /// Leaves per leafy branch.
    pub leaves_density: u32,
    /// Wind and time.
    pub wind: Wind,
    /// Levels of detail: the 3D view draws a coarser level, down to the
    /// impostor, as the tree gets smaller on screen.
    pub lod: bool,
}

impl Default for Params {
    fn default() -> Self {
        Params::of_scene(SceneId::D2)
    }
}

impl Params {
    /// The parameters of one of the assignment's scenes.
    pub fn of_scene(id: SceneId) -> Params {
        let spec = id.spec();
        let preset = sylva::preset::text(spec.preset).unwrap_or_default();
        // The scene's iterations are written into its text: the editor shows
        // the tree on screen.
        let text = match spec.grow.iterations {
            Some(n) => text::set(preset, Format::Lsys, None, Key::Iterations, &n.to_string())
                .unwrap_or_else(|| preset.to_string()),
            None => preset.to_string(),
        };
        let leaves = match spec.has_mesh() {
            true => spec.mesh,
            false => mesh::MeshOptions::default(),
        };
        Params {
            scene: Some(id.name().to_string()),
            source: Source::Preset(spec.preset.to_string()),
            text,
            seed: 0,
            stochastic: spec.grow.stochastic,
            simplify: spec.grow.simplify.is_some(),
            threshold: spec
                .grow
                .simplify
                .unwrap_or(sylva::scene::SIMPLIFY_THRESHOLD),
            model: ViewModel::of_scene(&spec),
            length_divisions: spec.mesh.length_divisions,
            radial_divisions: spec.mesh.radial_divisions,
            leaves_cutoff: leaves.leaves_cutoff,
            leaves_density: leaves.leaves_density,
            wind: Wind {
                playing: spec.animated,
                ..Wind::of(&spec.sim)
            },
            lod: false,
        }
    }

    /// Leaves the scene picked, if any, for a preset or a file: the scene's
    /// wind model gives way to the one used outside the scenes (physical).
    pub fn leave_scene(&mut self) {
        if self.scene.take().is_some() {
            self.wind.model = Wind::default().model;
        }
    }

    /// The scene picked, if any.
    pub fn scene_id(&self) -> Option<SceneId> {
        self.scene.as_deref().and_then(|s| SceneId::parse(s).ok())
    }

    /// Takes a loaded grammar's mode: a preset or file with stochastic rules
    /// is shown stochastic, one without deterministic.
    pub fn take_grammar_mode(&mut self, g: &Grammar) {
        self.stochastic = g.is_stochastic();
        // The leaves it asks for; where it does not say, the panel's stay.
        if let Some(n) = g.look.leaves_density {
            self.leaves_density = n.min(MAX_VIEW_LEAVES_DENSITY);
        }
        if let Some(c) = g.look.leaves_cutoff {
            self.leaves_cutoff = c.min(MAX_VIEW_LEAVES_CUTOFF);
        }
    }

    /// The text's format.
    pub fn format(&self) -> Format {
        match self.source.json_parts() {
            Some(_) => Format::Json,
            None => Format::Lsys,
        }
    }

    /// The preset picked in a JSON file of several.
    pub fn json_preset(&self) -> Option<&str> {
        self.source.json_parts().and_then(|(_, n)| n)
    }

    /// The value of a grammar key as typed in the text, if it is there.
    pub fn text_value(&self, key: Key) -> Option<&str> {
        text::value(&self.text, self.format(), self.json_preset(), key)
    }

    /// Writes `value` (formatted) for `key` into the text, in place; false
    /// when the text has no place for it (JSON that does not parse).
    pub fn set_text_value(&mut self, key: Key, value: &str) -> bool {
        let (format, preset) = (self.format(), self.json_preset().map(str::to_string));
        match text::set(&self.text, format, preset.as_deref(), key, value) {
            Some(t) => {
                self.text = t;
                true
            }
            None => false,
        }
    }

    /// Parses the editor's text as the source's format says.
    pub fn parse(&self) -> Result<Grammar, lsystem::ParseError> {
        let name = self.source.label();
        match self.source.json_parts() {
            Some((file, preset)) => lsystem::json::parse_json(&self.text, file, preset),
            None => lsystem::parse(&self.text, &name),
        }
    }

    /// The scene description the renderer and the stages follow: the picked
    /// scene's layout and camera (or one tree), this model, these divisions and
    /// leaves, the world for the mesh models and the black void for lines.
    pub fn spec(&self, g: &Grammar) -> SceneSpec {
        let template = self.scene_id().unwrap_or(match self.model {
            ViewModel::Skeleton => SceneId::A1,
            ViewModel::Simplification => SceneId::B1,
            ViewModel::Rough => SceneId::B2,
            ViewModel::Segments => SceneId::C1,
            ViewModel::Hermite => SceneId::C2,
        });
        let mut spec = template.spec();
        let scene_has_mesh = spec.has_mesh();
        spec.grow.iterations = Some(g.iterations);
        spec.grow.stochastic = self.stochastic && g.is_stochastic();
        spec.grow.seed = self.seed;
        // The simplification picture always simplifies, with this threshold.
        let simplify = self.simplify || self.model == ViewModel::Simplification;
        spec.grow.simplify = simplify.then_some(self.threshold);
        spec.view = self.model.view();
        if let Some(m) = self.model.mesh_model() {
            spec.mesh.model = m;
        }
        spec.mesh.length_divisions = self.length_divisions;
        spec.mesh.radial_divisions = self.radial_divisions;
        let leaves = self.model.has_mesh();
        spec.mesh.leaves_cutoff = if leaves { self.leaves_cutoff } else { 0.0 };
        spec.mesh.leaves_density = if leaves { self.leaves_density } else { 0 };
        if leaves && self.scene_id().is_none() {
            if let Some(size) = g.look.leaf_size {
                spec.mesh.cards = spec.mesh.cards.with_size(size, spec.mesh.cards.width);
            }
            // A preset's or file's tree is dressed as its grammar's
            // `leaves:`, `bark:` and `leaf:` keys say, as `sylva render`
            // dresses it; a textured bark without leaf cards, which the
            // renderer cannot draw, stays in flat colours.
            if let Ok(dress) = TextureArgs::none().resolve(None, &g.look, self.seed) {
                // The only refusal (bark without cards) leaves the textures
                // off, with the leaves already set.
                let _ = dress.put_on(&mut spec);
            }
        }
        // A mesh scene keeps its own world (e1's is widened to its tree).
        spec.world = match (self.model.has_mesh(), scene_has_mesh) {
            (true, true) => spec.world,
            (true, false) => sylva::scene::World::assignment(),
            (false, _) => sylva::scene::World::void(),
        };
        if self.model.has_mesh() {
            // One lit tree: A2's row of ten is a skeleton picture.
            spec.tree_offsets.truncate(1);
        }
        spec.animated = self.model.animatable();
        spec
    }

    /// Does the space bar give a new tree (a stochastic grammar shown stochastically)?
    pub fn reseedable(&self, grammar_is_stochastic: bool) -> bool {
        self.stochastic && grammar_is_stochastic
    }

    /// Brings every value into its range (settings files are user input).
    pub fn sanitize(&mut self) {
        let finite = |v: f64, d: f64| if v.is_finite() { v } else { d };
        self.threshold = if self.threshold.is_finite() {
            self.threshold.clamp(0.0, 3.2)
        } else {
            sylva::scene::SIMPLIFY_THRESHOLD
        };
        self.length_divisions = self.length_divisions.clamp(1, 64);
        self.radial_divisions = self.radial_divisions.clamp(3, 64);
        self.leaves_cutoff = if self.leaves_cutoff.is_finite() {
            self.leaves_cutoff.clamp(0.0, MAX_VIEW_LEAVES_CUTOFF)
        } else {
            0.1
        };
        self.leaves_density = self.leaves_density.min(MAX_VIEW_LEAVES_DENSITY);
        let w = &mut self.wind;
        let d = Wind::default();
        w.speed = finite(w.speed, d.speed).clamp(0.0, sylva::sim::params::MAX_WIND_SPEED);
        w.strength = finite(w.strength, d.strength).clamp(-100.0, 100.0);
        w.direction_degrees = finite(w.direction_degrees, 0.0).clamp(-360.0, 360.0);
        w.gravity = finite(w.gravity, d.gravity).clamp(-100.0, 100.0);
        w.stiffness = finite(w.stiffness, d.stiffness).clamp(0.0, 1e5);
        w.damping = finite(w.damping, d.damping).clamp(0.0, 1.0);
        w.time_scale = finite(w.time_scale, 1.0).clamp(0.0, 10.0);
        if self.scene_id().is_none() {
            self.scene = None;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenes_round_trip_through_the_spec() {
        for id in SceneId::ALL {
            let p = Params::of_scene(id);
            let g = p.parse().unwrap();
            let spec = p.spec(&g);
            let want = id.spec();
            let mut grow = spec.grow;
            if want.view == View::Simplification {
                // The picture simplifies with the panel's threshold, the scene's default.
                assert_eq!(grow.simplify, Some(sylva::scene::SIMPLIFY_THRESHOLD));
                grow.simplify = None;
            }
            assert_eq!(grow, want.grow, "{id:?}");
            assert_eq!(spec.view, want.view, "{id:?}");
            if want.has_mesh() {
                assert_eq!(spec.mesh, want.mesh, "{id:?}");
            }
            assert_eq!(spec.world, want.world, "{id:?}");
            assert_eq!(spec.camera, want.camera, "{id:?}");
            assert_eq!(spec.tree_offsets.len(), want.tree_offsets.len(), "{id:?}");
            assert_eq!(p.wind.playing, want.animated, "{id:?}");
            assert_eq!(p.wind.sim_params(), want.sim, "{id:?}");
            assert_eq!(g.axiom, sylva::preset::get(want.preset).unwrap().axiom);
            // The editor's text says the scene's iterations.
            assert_eq!(Some(g.iterations), want.grow.iterations, "{id:?}");
            assert_eq!(
                p.text_value(Key::Iterations),
                Some(g.iterations.to_string().as_str())
            );
        }
    }

    #[test]
    fn the_fields_edit_the_text_in_place() {
        let mut p = Params::of_scene(SceneId::C2);
        assert!(p.set_text_value(Key::Theta, "0.5"));
        assert!(p.set_text_value(Key::Iterations, "3"));
        let g = p.parse().unwrap();
        assert_eq!((g.theta, g.iterations), (0.5, 3));
        assert!(
            p.text.contains("# From the assignment"),
            "comments are kept: {}",
            p.text
        );
        // Out-of-range values stay as typed, and the parse says where.
        assert!(p.set_text_value(Key::Alpha, "-1"));
        assert_eq!(p.text_value(Key::Alpha), Some("-1"));
        let e = p.parse().unwrap_err();
        assert!(e.line > 0 && e.to_string().contains("alpha"), "{e}");
    }

    #[test]
    fn presets_carry_their_mode() {
        let mut p = Params::of_scene(SceneId::A1);
        assert!(!p.stochastic);
        let weed = sylva::preset::get("weed").unwrap();
        p.take_grammar_mode(&weed);
        assert!(p.stochastic && p.reseedable(weed.is_stochastic()));
        let ternary = sylva::preset::get("ternary").unwrap();
        p.take_grammar_mode(&ternary);
        assert!(!p.stochastic);
    }

    #[test]
    fn presets_and_files_are_dressed_as_their_grammar_says() {
        let dressed = |source: Source, text: &str| {
            let mut p = Params::of_scene(SceneId::C2);
            p.leave_scene();
            p.source = source;
            p.text = text.to_string();
            let g = p.parse().unwrap();
            p.spec(&g)
        };
        let preset = |name: &str| {
            dressed(
                Source::Preset(name.into()),
                sylva::preset::text(name).unwrap(),
            )
        };
        let grid = sylva::texture::LEAF_ATLAS_GRID;
        let birch = preset("silver-birch");
        assert_eq!(birch.mesh.leaves, mesh::LeafKind::Cards);
        let tex = birch.textures.expect("the birch is textured");
        assert_eq!(tex.bark, sylva::texture::BarkStyle::Smooth);
        assert_eq!((birch.mesh.cards.cols, birch.mesh.cards.rows), (grid, grid));
        assert!(!birch.mesh.cards.crossed);
        let spruce = preset("norway-spruce");
        assert!(spruce.textures.is_some() && spruce.mesh.cards.crossed);
        // The assignment's presets stay flat with their own leaves.
        let small = preset("small-tree");
        assert!(small.textures.is_none());
        assert_eq!(small.mesh.leaves, mesh::LeafKind::Auto);
        // A textured bark on triangles cannot be drawn: flat, triangles kept.
        let bark_only = dressed(
            Source::File("bark.lsys".into()),
            "axiom: F\nleaves: triangles\nbark: plated\nF -> F[+F]F\n",
        );
        assert!(bark_only.textures.is_none());
        assert_eq!(bark_only.mesh.leaves, mesh::LeafKind::Triangles);
        // A scene keeps its own dress.
        let p = Params::of_scene(SceneId::E1);
        assert_eq!(
            p.spec(&p.parse().unwrap()).textures,
            SceneId::E1.spec().textures
        );
    }

    #[test]
    fn json_sources_parse_as_json() {
        let s = Source::File("presets.json:SmallTree".into());
        assert_eq!(s.json_parts(), Some(("presets.json", Some("SmallTree"))));
        assert_eq!(s.path(), Some("presets.json"));
        assert_eq!(Source::File("a.lsys".into()).json_parts(), None);
        let p = Params {
            source: Source::File("t.json".into()),
            text: r#"{"theta": 0.3, "alpha": 0.2, "decay": 0.9, "iters": 2, "str": "A", "dict": {"A": {"default": "BA"}}}"#.into(),
            ..Params::default()
        };
        assert_eq!(p.parse().unwrap().iterations, 2);
    }

    #[test]
    fn settings_json_round_trips_and_bad_values_are_repaired() {
        let p = Params::of_scene(SceneId::A2);
        let json = serde_json::to_string(&p).unwrap();
        let back: Params = serde_json::from_str(&json).unwrap();
        assert_eq!(back, p);
        let mut odd: Params = serde_json::from_str(
            r#"{"scene": "zz", "radial_divisions": 0, "wind": {"damping": 7}}"#,
        )
        .unwrap();
        odd.sanitize();
        assert_eq!(odd.scene, None);
        assert_eq!(odd.radial_divisions, 3);
        assert_eq!(odd.wind.damping, 1.0);
        assert!(odd.wind.sim_params().validate().is_ok());
    }
}
