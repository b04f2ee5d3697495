//! `sylva render`: one of the scenes (the assignment's eight and e1), or any tree, drawn by
//! `sylva-render` into a PNG, or an animation (GIF or APNG) of the tree in the wind.

use crate::args::{parse_size, MeshArgs, SceneArg, Size, TextureArgs};
use crate::output::{keep_stdout_for, write_one, Output};
use crate::progress::Progress;
use crate::source::{flag_error, mesh_flag_error, GrowArgs, SimplifyArg};
use anyhow::{bail, Context, Result};
use clap::ValueEnum;
use std::fmt;
use std::path::PathBuf;
use std::time::Instant;
use sylva::pipeline::Event;
use sylva::scene::{self, Animated, Camera, GrownTree, SceneId, SceneSpec, View};
use sylva::Tree;
use sylva_render::animation::{self, AnimationEncoder, AnimationFormat};
use sylva_render::{Gpu, Offscreen, SceneGpu};

/// How `render` draws the tree of a source (each as the scene it names).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RenderModel {
    /// The skeleton as white lines (as a1).
    Skeleton,
    /// End points before and after simplification over the simplified skeleton (as b1).
    Simplification,
    /// Hermite sections: centre lines, rings and frame ticks (as c1).
    Segments,
    /// Rough cylinders and square leaves in the world (as b2).
    Rough,
    /// Continuous Hermite bark and triangle leaves in the world (as c2).
    Hermite,
}

impl RenderModel {
    /// The scene whose view, look and mesh model this drawing takes.
    fn template(self) -> SceneId {
        match self {
            RenderModel::Skeleton => SceneId::A1,
            RenderModel::Simplification => SceneId::B1,
            RenderModel::Segments => SceneId::C1,
            RenderModel::Rough => SceneId::B2,
            RenderModel::Hermite => SceneId::C2,
        }
    }
}

impl fmt::Display for RenderModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.to_possible_value() {
            Some(v) => f.write_str(v.get_name()),
            None => Ok(()),
        }
    }
}

/// The tree, mesh and texture flags, which a scene (`--scene`) sets itself.
const TREE_FLAGS: [&str; 11] = [
    "source",
    "iterations",
    "stochastic",
    "max_symbols",
    "simplify",
    "model",
    "mesh",
    "bark_style",
    "leaf_form",
    "bark_texture",
    "leaf_texture",
];

/// Arguments of `sylva render`.
#[derive(clap::Args)]
pub struct Args {
    /// One of the scenes (its own grammar, growth, mesh, textures and look).
    #[arg(long, value_enum, ignore_case = true, conflicts_with_all = TREE_FLAGS)]
    pub scene: Option<SceneArg>,
    /// Or a preset name (see `sylva presets`) or a grammar file (.lsys, .json, FILE.json:NAME).
    pub source: Option<String>,
    /// The same as the positional source: a preset name or a grammar file.
    #[arg(long, conflicts_with_all = ["source", "scene"])]
    pub preset: Option<String>,
    /// How the grammar grows (with a source; `--seed` also seeds a scene).
    #[command(flatten)]
    pub grow: GrowArgs,
    #[command(flatten)]
    pub simplify: SimplifyArg,
    /// How a source's tree is drawn.
    #[arg(long, value_enum, default_value_t = RenderModel::Hermite)]
    pub model: RenderModel,
    /// The meshes of a source's tree (rough and hermite; the divisions also
    /// shape the segments).
    #[command(flatten)]
    pub mesh: MeshArgs,
    /// A source's textures, as `generate` takes them (the grammar's `leaves:`,
    /// `bark:` and `leaf:` keys, or these flags); drawn with leaf cards.
    #[command(flatten)]
    pub textures: TextureArgs,
    /// Wind and gravity of the animation (defaults: the assignment's).
    #[command(flatten)]
    pub wind: super::simulate::WindArgs,
    /// Image size.
    #[arg(long, default_value = "1920x1080", value_name = "WxH", value_parser = parse_size)]
    pub size: Size,
    /// Output file: .png for a picture; .gif or .png (APNG) with --frames.
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// Simulated seconds of wind from rest before the (first) frame (animated scenes, or a source).
    #[arg(long)]
    pub time: Option<f64>,
    /// Write an animation of this many frames.
    #[arg(long)]
    pub frames: Option<u32>,
    /// Frames per second of the animation.
    #[arg(long, default_value_t = 30)]
    pub fps: u32,
    /// Draw level K of the tree's levels of detail (0 the full tree; as
    /// `generate --lod N` makes them, the last, N - 1, the impostor).
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(0..=7))]
    pub lod: Option<u32>,
    /// With --lod: how many levels there are (the last the impostor).
    #[arg(long, value_name = "N", default_value_t = 3, requires = "lod",
          value_parser = clap::value_parser!(u32).range(2..=8))]
    pub lods: u32,
    /// With --lod: side in pixels of each of the impostor's views.
    #[arg(long, value_name = "PX", default_value_t = sylva_render::impostor::DEFAULT_CELL, requires = "lod",
          value_parser = clap::value_parser!(u32).range(16..=2048))]
    pub impostor_size: u32,
    /// Also draw the frame this many more times and print the mean ms per frame.
    #[arg(long, value_name = "N")]
    pub measure: Option<u32>,
}

/// The most simulated seconds `--time` may ask for (360,000 steps at the default dt).
const MAX_TIME: f64 = 3600.0;

/// The scene to draw and its grown trees.
fn prepare(a: &mut Args, aspect: f32) -> Result<(SceneSpec, Vec<GrownTree>)> {
    if a.source.is_none() {
        a.source = a.preset.take();
    }
    if let Some(SceneArg(id)) = a.scene {
        let spec = id.spec();
        let trees = spec
            .grow(a.grow.seed)
            .with_context(|| format!("growing scene {}", id.name()))?;
        return Ok((spec, trees));
    }
    let Some(source) = &a.source else {
        bail!("say what to render: --scene a1..e1, or a preset name or grammar file");
    };
    let mut spec = a.model.template().spec();
    spec.grow = a.grow.options(a.simplify);
    spec.grow.validate().map_err(flag_error)?;
    let tree = Tree::load(source)?;
    spec.mesh = a
        .mesh
        .options(spec.mesh.model, a.grow.seed, &tree.grammar().look);
    let dress = a
        .textures
        .resolve(a.mesh.leaves, &tree.grammar().look, a.grow.seed)?;
    dress.put_on(&mut spec)?;
    spec.mesh.validate().map_err(|e| mesh_flag_error(&e))?;
    let mut progress = Progress::new();
    let trees = spec.grow_grammar(tree.grammar(), a.grow.seed, &mut |e: &Event| {
        progress.update(&e.to_string());
        true
    })?;
    progress.finish();
    let grown = &trees[0].tree;
    if grown.skeleton().is_empty() {
        bail!("{source}: the grammar makes no branch, nothing to draw");
    }
    let s = grown.skeleton().stats();
    let (mut lo, mut hi) = (glam::Vec3::from(s.bbox_min), glam::Vec3::from(s.bbox_max));
    if spec.has_mesh() {
        // Room for the leaves, and the camera above the ground.
        let pad = glam::Vec3::splat(grown.alpha());
        (lo, hi) = (lo - pad, hi + pad);
        lo.y = lo.y.max(0.0);
    }
    spec.camera = Camera::framing(lo, hi, aspect);
    spec.world = spec.world.covering(lo, hi);
    Ok((spec, trees))
}

/// Runs the command.
pub fn run(mut a: Args) -> Result<()> {
    let Size {
        width: w,
        height: h,
    } = a.size;
    if !(1..=1000).contains(&a.fps) {
        bail!("--fps {}: expected 1..=1000", a.fps);
    }
    if let Some(t) = a.time {
        if !(t.is_finite() && (0.0..=MAX_TIME).contains(&t)) {
            bail!("--time {t}: expected simulated seconds in 0..={MAX_TIME}");
        }
    }
    if let Some(n) = a.frames {
        if !(1..=100_000).contains(&n) {
            bail!("--frames {n}: expected 1..=100000 frames");
        }
    }
    if let Some(n) = a.frames {
        let end = a.time.unwrap_or(0.0) + n as f64 / a.fps as f64;
        if end > MAX_TIME {
            bail!(
                "--frames {n} at {} fps from --time {} ends at {end} simulated seconds, over the limit of {MAX_TIME}",
                a.fps,
                a.time.unwrap_or(0.0)
            );
        }
    }
    if a.time.is_some() || a.frames.is_some() {
        let dt = a.wind.params()?.dt;
        let end = a.time.unwrap_or(0.0) + a.frames.unwrap_or(0) as f64 / a.fps as f64;
        let steps = (end / dt).round();
        if steps > super::simulate::MAX_STEPS {
            bail!(
                "--time/--frames end at {end} simulated seconds, {steps} steps of --dt {dt}: over the limit of {} steps",
                super::simulate::MAX_STEPS
            );
        }
    }
    if let Some(k) = a.lod {
        if k >= a.lods {
            bail!(
                "--lod {k}: there are --lods {} levels, 0 to {}",
                a.lods,
                a.lods - 1
            );
        }
    }
    if let Some(n) = a.measure {
        if !(1..=10_000).contains(&n) {
            bail!("--measure {n}: expected 1..=10000 frames");
        }
    }
    let format = match a.frames {
        Some(_) => Some(AnimationFormat::from_path(&a.output).with_context(|| {
            format!(
                "{}: an animation is written as .gif or .png (APNG)",
                a.output.display()
            )
        })?),
        None => {
            if AnimationFormat::from_path(&a.output) != Some(AnimationFormat::Apng) {
                bail!("{}: a picture is written as .png", a.output.display());
            }
            None
        }
    };
    let out = Output::check(&a.output)?;
    keep_stdout_for([&out])?;
    let start = Instant::now();
    let aspect = a.size.aspect();
    let (spec, trees) = prepare(&mut a, aspect)?;
    let animated = a.time.is_some() || a.frames.is_some();
    if animated && !(spec.animated || a.source.is_some()) {
        bail!(
            "scene {} is not animated: --time and --frames apply to d1, d2, e1 or a source",
            spec.id.name()
        );
    }
    if animated && matches!(spec.view, View::Simplification | View::Segments) {
        bail!("the {} view is not animated", spec.title);
    }
    let mut content = spec.content(&trees, a.grow.seed).map_err(flag_error)?;
    let gpu = Gpu::new()?;
    eprintln!("adapter: {}", gpu.adapter_description());
    if let Some(k) = a.lod {
        let level = (k, a.lods);
        crate::lod::level_content(&gpu, &mut content, &spec, &trees, level, a.impostor_size)?;
    }
    let grown_time = start.elapsed();

    let mut off = Offscreen::new(&gpu, w, h)?;
    let joints = trees.first().map_or(1, |t| t.tree.skeleton().len().max(1));
    let mut drawn = SceneGpu::new(&off.renderer, &gpu.device, &gpu.queue, &content, joints)?;
    let mut anim = match (animated || spec.animated, trees.first()) {
        (true, Some(t)) => Some(Animated::new(t, &a.wind.params_or(spec.sim.model)?)?),
        _ => None,
    };
    let t0 = a.time.unwrap_or(0.0);
    let pose_at = |anim: &mut Option<Animated>, drawn: &mut SceneGpu, t: f64| -> Result<()> {
        if let Some(an) = anim {
            an.advance_to(t)?;
            if spec.has_mesh() {
                drawn.set_pose(&gpu.queue, an.pose())?;
            } else {
                let lines = vec![scene::LineBatch {
                    segments: an.segments(),
                    color: scene::Color::WHITE,
                }];
                drawn.set_lines(&gpu.device, &gpu.queue, &lines);
            }
        }
        Ok(())
    };
    pose_at(&mut anim, &mut drawn, t0)?;
    let render_start = Instant::now();
    match (a.frames, format) {
        (Some(n), Some(fmt)) => {
            write_one(&out, |out| {
                let mut enc = AnimationEncoder::new(out, fmt, w, h, n, a.fps)?;
                for k in 0..n {
                    pose_at(&mut anim, &mut drawn, t0 + k as f64 / a.fps as f64)?;
                    let img = drawn.with_frame(&spec, |f| off.render(&gpu, f))?;
                    enc.push(&img)?;
                }
                enc.finish()?;
                Ok(())
            })?;
            println!(
                "wrote {} ({n} frames at {} fps, {w}x{h}, {:.1} s)",
                a.output.display(),
                a.fps,
                render_start.elapsed().as_secs_f64()
            );
        }
        _ => {
            let img = drawn.with_frame(&spec, |f| off.render(&gpu, f))?;
            write_one(&out, |out| Ok(animation::write_png(out, &img)?))?;
            let what = match &a.source {
                Some(src) => format!("{src} as {}", a.model),
                None => format!("scene {} {}", spec.id.name(), spec.title),
            };
            println!(
                "wrote {} ({w}x{h}, {what}, grown and meshed in {:.0} ms, drawn in {:.0} ms)",
                a.output.display(),
                grown_time.as_secs_f64() * 1e3,
                render_start.elapsed().as_secs_f64() * 1e3
            );
        }
    }
    if let Some(tree) = &drawn.tree {
        println!("triangles: {}", tree.triangle_count());
    }
    if let Some(n) = a.measure {
        // Animated scenes move on by 1/60 s per measured frame (simulate,
        // upload the pose, redraw the shadow map), as in a live window.
        let mut t_sim = anim.as_ref().map_or(0.0, |an| an.time());
        let mut frame = |read: bool| -> Result<()> {
            if anim.is_some() {
                t_sim += 1.0 / 60.0;
                pose_at(&mut anim, &mut drawn, t_sim)?;
            }
            if read {
                drawn.with_frame(&spec, |f| off.render(&gpu, f))?;
            } else {
                drawn.with_frame(&spec, |f| off.draw(&gpu, f))?;
            }
            Ok(())
        };
        let t = Instant::now();
        for _ in 0..n {
            frame(false)?;
        }
        let draw_ms = t.elapsed().as_secs_f64() * 1e3 / n as f64;
        let t = Instant::now();
        for _ in 0..n {
            frame(true)?;
        }
        let read_ms = t.elapsed().as_secs_f64() * 1e3 / n as f64;
        println!(
            "{w}x{h} on {}: {draw_ms:.1} ms per frame drawn{}, {read_ms:.1} ms with readback (mean of {n})",
            gpu.adapter_description(),
            if anim.is_some() { " (animated)" } else { "" }
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    #[test]
    fn a_tiny_step_cannot_make_a_pose_take_forever() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("t.png");
        let o = out.to_str().unwrap();
        let line = [
            "render", "--scene", "d2", "--time", "3600", "--dt", "1e-7", "-o", o,
        ];
        let a = Cli::try_parse_from(line).unwrap().args;
        let e = format!("{:#}", run(a).unwrap_err());
        assert!(e.contains("over the limit of 10000000 steps"), "{e}");
        assert!(!out.exists());
    }

    #[test]
    fn a_scene_refuses_the_tree_and_mesh_flags() {
        let parse = |extra: &[&str]| {
            let line = ["render", "--scene", "c2", "-o", "x.png"];
            Cli::try_parse_from(line.iter().chain(extra))
        };
        for flags in [
            &["small-tree"][..],
            &["-n", "3"],
            &["--stochastic"],
            &["--max-symbols", "100"],
            &["--simplify"],
            &["--model", "rough"],
            &["--length-divisions", "3"],
            &["--radial-divisions", "6"],
            &["--leaves-cutoff", "0.2"],
            &["--leaves-density", "3"],
            &["--max-vertices", "1000"],
        ] {
            let e = parse(flags).err().unwrap_or_else(|| panic!("{flags:?}"));
            assert_eq!(e.kind(), clap::error::ErrorKind::ArgumentConflict, "{e}");
            assert!(e.to_string().contains("'--scene <SCENE>'"), "{e}");
        }
        let a = parse(&["--seed", "3", "--size", "64x36", "--dt", "0.02"])
            .unwrap()
            .args;
        assert_eq!((a.scene, a.grow.seed), (Some(SceneArg(SceneId::C2)), 3));
        assert_eq!(a.size.to_string(), "64x36");
        let a = Cli::try_parse_from(["render", "--scene", "D1", "-o", "x.png"]).unwrap();
        assert_eq!(a.args.scene, Some(SceneArg(SceneId::D1)));
    }

    #[test]
    fn bad_values_are_usage_errors_naming_the_flag() {
        use clap::error::ErrorKind::{InvalidValue, ValueValidation};
        for (line, flag, kind) in [
            (
                &["render", "--scene", "e2", "-o", "x.png"][..],
                "--scene",
                InvalidValue,
            ),
            (
                &["render", "t", "--model", "smooth", "-o", "x.png"],
                "--model",
                InvalidValue,
            ),
            (
                &["render", "t", "--size", "0x10", "-o", "x.png"],
                "--size",
                ValueValidation,
            ),
        ] {
            let e = Cli::try_parse_from(line).err().unwrap();
            assert_eq!(e.kind(), kind, "{e}");
            assert!(e.to_string().contains(flag), "{e}");
        }
    }
}
