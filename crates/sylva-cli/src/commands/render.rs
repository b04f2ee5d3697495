//! `sylva render`: one of the assignment's scenes, or any tree, drawn by
//! `sylva-render` into a PNG, or an animation (GIF or APNG) of the tree in the wind.

use crate::output::{keep_stdout_for, write_one, Output};
use crate::progress::Progress;
use crate::source::flag_error;
use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::time::Instant;
use sylva::lsystem;
use sylva::pipeline::Event;
use sylva::scene::{self, Animated, Camera, GrownTree, SceneId, SceneSpec, View};
use sylva::Tree;
use sylva_render::animation::{self, AnimationEncoder, AnimationFormat};
use sylva_render::{Gpu, Offscreen, SceneGpu};

/// Arguments of `sylva render`.
#[derive(clap::Args)]
pub struct Args {
    /// One of the assignment's scenes: a1, a2, b1, b2, c1, c2, d1, d2.
    #[arg(long, value_parser = parse_scene, conflicts_with = "source")]
    pub scene: Option<SceneId>,
    /// Or a preset name (see `sylva presets`) or a grammar file (.lsys, .json, FILE.json:NAME).
    pub source: Option<String>,
    /// The same as the positional source: a preset name or a grammar file.
    #[arg(long, conflicts_with_all = ["source", "scene"])]
    pub preset: Option<String>,
    /// Rewriting iterations of a source (default: the grammar's own).
    #[arg(long, short = 'n', conflicts_with = "scene")]
    pub iterations: Option<u32>,
    /// Use the stochastic rules (with a source; the scenes say their own mode).
    #[arg(long, conflicts_with = "scene")]
    pub stochastic: bool,
    /// Seed of the stochastic choices and of the leaves.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Merge straight runs; the optional value is the angle threshold in radians.
    #[arg(long, num_args = 0..=1, default_missing_value = "1e-4", value_name = "THRESHOLD", conflicts_with = "scene")]
    pub simplify: Option<f32>,
    /// How a source's tree is drawn: skeleton, rough or hermite.
    #[arg(long, default_value = "hermite", conflicts_with = "scene")]
    pub model: String,
    /// Hermite samples per branch.
    #[arg(long, default_value_t = 4, conflicts_with = "scene")]
    pub length_divisions: u32,
    /// Points per ring / cylinder sides.
    #[arg(long, default_value_t = 5, conflicts_with = "scene")]
    pub radial_divisions: u32,
    /// Leaves grow on branches with a0 < alpha * cutoff.
    #[arg(long, default_value_t = 0.1, conflicts_with = "scene")]
    pub leaves_cutoff: f32,
    /// Leaves per leafy branch.
    #[arg(long, default_value_t = 10, conflicts_with = "scene")]
    pub leaves_density: u32,
    /// Limit on the mesh's vertices (bark and leaves), checked before it is built.
    #[arg(long, default_value_t = sylva::mesh::options::DEFAULT_MAX_VERTICES)]
    pub max_vertices: u64,
    /// Wind and gravity of the animation (defaults: the assignment's).
    #[command(flatten)]
    pub wind: super::simulate::WindArgs,
    /// Growth limit: the most symbols one iteration may produce.
    #[arg(long, default_value_t = lsystem::DEFAULT_MAX_SYMBOLS)]
    pub max_symbols: u64,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1920x1080")]
    pub size: String,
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
    /// Also draw the frame this many more times and print the mean ms per frame.
    #[arg(long, value_name = "N")]
    pub measure: Option<u32>,
}

/// The most simulated seconds `--time` may ask for (360,000 steps at the default dt).
const MAX_TIME: f64 = 3600.0;

fn parse_scene(s: &str) -> Result<SceneId, String> {
    SceneId::parse(s).map_err(|e| e.to_string())
}

/// Parses `WIDTHxHEIGHT` given to `--size`.
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    parse_size_of("--size", s)
}

/// Parses `WIDTHxHEIGHT` given to `flag` (named in the errors).
pub fn parse_size_of(flag: &str, s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("{flag} {s}: expected WIDTHxHEIGHT, e.g. 1920x1080"))?;
    let parse = |v: &str, what| -> Result<u32> {
        let n: u32 = v
            .trim()
            .parse()
            .with_context(|| format!("{flag} {s}: the {what} `{v}` is not a whole number"))?;
        if !(1..=16384).contains(&n) {
            bail!("{flag} {s}: the {what} must be 1..=16384 pixels");
        }
        Ok(n)
    };
    Ok((parse(w, "width")?, parse(h, "height")?))
}

/// The scene to draw and its grown trees.
fn prepare(a: &mut Args, aspect: f32) -> Result<(SceneSpec, Vec<GrownTree>)> {
    if a.source.is_none() {
        a.source = a.preset.take();
    }
    if let Some(id) = a.scene {
        let spec = id.spec();
        let trees = spec
            .grow(a.seed)
            .with_context(|| format!("growing scene {}", id.name()))?;
        return Ok((spec, trees));
    }
    let Some(source) = &a.source else {
        bail!("say what to render: --scene a1..d2, or a preset name or grammar file");
    };
    let template = match a.model.as_str() {
        "skeleton" => SceneId::A1,
        "rough" => SceneId::B2,
        "hermite" => SceneId::C2,
        m => bail!("--model {m}: expected skeleton, rough or hermite"),
    };
    let mut spec = template.spec();
    let grow = &mut spec.grow;
    grow.iterations = a.iterations;
    grow.stochastic = a.stochastic;
    grow.seed = a.seed;
    grow.simplify = a.simplify;
    grow.max_symbols = a.max_symbols;
    grow.validate().map_err(flag_error)?;
    let has_mesh = spec.has_mesh();
    let mesh = &mut spec.mesh;
    mesh.length_divisions = a.length_divisions;
    mesh.radial_divisions = a.radial_divisions;
    mesh.max_vertices = a.max_vertices;
    if has_mesh {
        mesh.leaves_cutoff = a.leaves_cutoff;
        mesh.leaves_density = a.leaves_density;
    }
    let tree = Tree::load(source)?;
    let mut progress = Progress::new();
    let trees = spec.grow_grammar(tree.grammar(), a.seed, &mut |e: &Event| {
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
    let (w, h) = parse_size(&a.size)?;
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
    let (spec, trees) = prepare(&mut a, w as f32 / h as f32)?;
    let animated = a.time.is_some() || a.frames.is_some();
    if animated && !(spec.animated || a.source.is_some()) {
        bail!(
            "scene {} is not animated: --time and --frames apply to d1, d2 or a source",
            spec.id.name()
        );
    }
    if animated && matches!(spec.view, View::Simplification | View::Segments) {
        bail!("the {} view is not animated", spec.title);
    }
    let content = spec.content(&trees, a.seed).map_err(flag_error)?;
    let grown_time = start.elapsed();

    let gpu = Gpu::new()?;
    eprintln!("adapter: {}", gpu.adapter_description());
    let mut off = Offscreen::new(&gpu, w, h)?;
    let joints = trees.first().map_or(1, |t| t.tree.skeleton().len().max(1));
    let mut drawn = SceneGpu::new(&off.renderer, &gpu.device, &gpu.queue, &content, joints)?;
    let mut anim = match (animated || spec.animated, trees.first()) {
        (true, Some(t)) => Some(Animated::new(t, &a.wind.params()?)?),
        _ => None,
    };
    let t0 = a.time.unwrap_or(0.0);
    let pose_at = |anim: &mut Option<Animated>, drawn: &mut SceneGpu, t: f64| -> Result<()> {
        if let Some(an) = anim {
            an.advance_to(t);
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
    fn sizes_parse_and_bad_ones_say_why() {
        assert_eq!(parse_size("1920x1080").unwrap(), (1920, 1080));
        assert_eq!(parse_size("320X180").unwrap(), (320, 180));
        for bad in ["1920", "0x10", "10x0", "axb", "20000x10", "-1x5"] {
            let e = parse_size(bad).unwrap_err().to_string();
            assert!(e.contains(bad), "{bad}: {e}");
        }
        let e = parse_size_of("--png-size", "0x0").unwrap_err().to_string();
        assert!(e.starts_with("--png-size 0x0: the width"), "{e}");
    }
}
