//! `sylva simulate`: runs the wind-and-gravity model headless and prints, per
//! second of simulated time, the numbers that show it is stable (length error,
//! joint gap, bend, tip speed); `--json` writes them.

use crate::output::{keep_stdout_for, write_one, Output, Outputs};
use crate::progress::Progress;
use crate::source::{SimplifyArg, TreeArgs};
use anyhow::{bail, Context, Result};
use glam::DVec3;
use std::path::PathBuf;
use std::time::Instant;
use sylva::export::animated::{self, AnimationOptions};
use sylva::mesh::TreeMesh;
use sylva::sim::{SimParams, WindModel};
use sylva::Grown;

/// Which wind model moves the tree (`--wind-model`).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum WindModelArg {
    /// The assignment's model (restitution `stiffness * a0 * phi^2`, the
    /// wind `(u(t), 0, v(t)) / sqrt(mass)`).
    Tp3,
    /// Beam physics in SI units in a gusty wind field.
    Physical,
}

impl From<WindModelArg> for WindModel {
    fn from(m: WindModelArg) -> WindModel {
        match m {
            WindModelArg::Tp3 => WindModel::Tp3,
            WindModelArg::Physical => WindModel::Physical,
        }
    }
}

/// The model's options, shared by the commands that animate a tree.
#[derive(clap::Args, Clone, Debug)]
pub struct WindArgs {
    /// Wind model: tp3 (the assignment's) or physical (beam physics in SI
    /// units). Default: physical, except render's scenes d1 and d2 (tp3).
    #[arg(long, value_enum)]
    pub wind_model: Option<WindModelArg>,
    /// Step of simulated time, seconds.
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
    pub dt: f64,
    /// tp3: velocity kept after each step, in [0, 1].
    #[arg(long, default_value_t = 0.7, allow_negative_numbers = true)]
    pub damping: f64,
    /// tp3: restitution factor (a bend of phi adds stiffness * a0 * phi^2).
    #[arg(long, default_value_t = 1000.0, allow_negative_numbers = true)]
    pub stiffness: f64,
    /// tp3: factor on the wind's strength (0: no wind).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub wind_scale: f64,
    /// physical: mean wind speed at 10 m height, m/s (0: no wind).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub wind_speed: f64,
    /// physical: a steady mean wind, without gusts.
    #[arg(long)]
    pub no_gusts: bool,
    /// physical: seed of the gusts.
    #[arg(long, default_value_t = 0)]
    pub wind_seed: u64,
    /// physical: the tree's size in metres (its rest skeleton's largest
    /// extent: the height of an upright tree).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub tree_size: f64,
    /// Turn of the wind about +Y, radians.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub wind_direction: f64,
    /// Factor on gravity (0: no gravity).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub gravity_scale: f64,
}

impl WindArgs {
    /// The checked model parameters, the physical model unless
    /// `--wind-model` says otherwise.
    pub fn params(&self) -> Result<SimParams> {
        self.params_or(WindModel::Physical)
    }

    /// The checked model parameters, `default` unless `--wind-model` names one.
    pub fn params_or(&self, default: WindModel) -> Result<SimParams> {
        let model = self.wind_model.map_or(default, WindModel::from);
        let mut p = SimParams::physical().with_model(model);
        p.dt = self.dt;
        p.damping = self.damping;
        p.stiffness = self.stiffness;
        p.wind_scale = self.wind_scale;
        p.wind_speed = self.wind_speed;
        p.gusts = !self.no_gusts;
        p.seed = self.wind_seed;
        p.tree_size = self.tree_size;
        p.wind_direction = self.wind_direction;
        p.gravity_scale = self.gravity_scale;
        p.validate().context("invalid wind/gravity option")?;
        Ok(p)
    }
}

/// The animated export's options of `sylva generate`.
#[derive(clap::Args, Clone, Debug)]
pub struct AnimateArgs {
    /// Write a skinned .glb animated by this many seconds of simulated wind.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub animate: Option<f64>,
    /// Frames per second of the animation (at most one per step).
    #[arg(
        long,
        default_value_t = 30.0,
        requires = "animate",
        allow_negative_numbers = true
    )]
    pub fps: f64,
    /// Most bones in the skin: nodes are merged into bones beyond it (whole
    /// chains and small subtrees follow one bone, the clip re-fitted); 0
    /// keeps one joint per node.
    #[arg(long, value_name = "N", default_value_t = sylva::export::DEFAULT_MAX_JOINTS, requires = "animate")]
    pub max_joints: usize,
    #[command(flatten)]
    pub wind: WindArgs,
}

/// Levels of detail an animated file carries after the full tree.
pub struct LodsOut<'a> {
    /// The tree's node name.
    pub name: &'a str,
    /// The coarser levels.
    pub lods: &'a sylva::pipeline::Lods,
    /// The impostor, when drawn.
    pub impostor: Option<(
        &'a sylva::mesh::lod::Impostor,
        &'a sylva::export::ImpostorPngs,
    )>,
}

impl AnimateArgs {
    /// The checked options, `None` when not animating; `glb` says whether
    /// the output is a .glb (the only format that animates).
    pub fn options(&self, glb: bool) -> Result<Option<(SimParams, AnimationOptions)>> {
        let Some(seconds) = self.animate else {
            return Ok(None);
        };
        if !glb {
            bail!("--animate needs a .glb output (OBJ has no animation)");
        }
        let params = self.wind.params()?;
        let opts = AnimationOptions::new(seconds, self.fps);
        if let Err(e) = opts.frames(params.dt) {
            match e {
                animated::AnimatedError::Option {
                    name,
                    value,
                    expected,
                } => {
                    let flag = if name == "seconds" { "animate" } else { name };
                    bail!("--{flag} {value}: must be {expected}")
                }
                e => return Err(e.into()),
            }
        }
        Ok(Some((params, opts)))
    }

    /// Checks the joint and size limits for a skeleton of `nodes` nodes
    /// before any mesh is built.
    pub fn check_skeleton(&self, nodes: usize) -> Result<()> {
        if let Some(seconds) = self.animate {
            let frames = (seconds * self.fps).round() as usize + 1;
            animated::check_limits(nodes, frames)?;
        }
        Ok(())
    }

    /// Simulates and writes the animated .glb of `grown` dressed in `mesh`
    /// (its materials textured by `pngs` when given, its vertex data
    /// stored as `compression` says) to `out`, one of `outputs`; returns a
    /// line describing the clip.
    #[allow(clippy::too_many_arguments)]
    pub fn write(
        &self,
        outputs: &mut Outputs,
        out: &Output,
        grown: &Grown,
        mesh: &TreeMesh,
        pngs: Option<&sylva::export::TexturePngs>,
        compression: sylva::export::Compression,
        lods: Option<LodsOut<'_>>,
    ) -> Result<String> {
        let (params, opts) = self.options(true)?.context("not animating")?;
        let t = Instant::now();
        let (sim, clip) = grown
            .record(&params, &opts)
            .map_err(crate::source::flag_error)?;
        let sim_time = t.elapsed();
        let opts = sylva::export::GlbOptions::default()
            .with_compression(compression)
            .with_max_joints(self.max_joints);
        let joints = match lods {
            Some(LodsOut {
                name,
                lods,
                impostor,
            }) => lods.write_animated_glb_to(
                grown, outputs, out, name, mesh, impostor, &clip, pngs, &opts,
            ),
            None => grown.write_animated_glb_to(outputs, out, mesh, &clip, pngs, &opts),
        }
        .map_err(crate::source::flag_error)?;
        let nodes = grown.skeleton().len();
        let joints = if joints == nodes {
            format!("{joints} joints")
        } else {
            format!(
                "{joints} joints ({nodes} nodes merged, --max-joints {})",
                self.max_joints
            )
        };
        Ok(format!(
            "{}, {} frames over {:.3} s of wind ({} steps, {:.1} ms simulated)",
            joints,
            clip.times.len(),
            clip.times.last().copied().unwrap_or(0.0),
            sim.step_count(),
            sim_time.as_secs_f64() * 1e3
        ))
    }
}

/// Most steps one run may take.
pub const MAX_STEPS: f64 = sylva::sim::MAX_STEPS as f64;

/// Arguments of `sylva simulate`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub tree: TreeArgs,
    #[command(flatten)]
    pub simplify: SimplifyArg,
    /// Simulated seconds to run.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub seconds: f64,
    #[command(flatten)]
    pub wind: WindArgs,
    /// Write the per-second statistics to this JSON file.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// The worst values over one second of simulated time.
#[derive(Clone, Copy, Debug, Default)]
struct Second {
    /// Which second (1 = the first).
    second: u64,
    max_length_error: f64,
    max_p0_gap: f64,
    max_bend_degrees: f64,
    max_sway_degrees: f64,
    max_tip_speed: f64,
}

impl Second {
    fn to_json(self) -> serde_json::Value {
        serde_json::json!({
            "second": self.second,
            "max_length_error": self.max_length_error,
            "max_p0_gap": self.max_p0_gap,
            "max_bend_degrees": self.max_bend_degrees,
            "max_sway_degrees": self.max_sway_degrees,
            "max_tip_speed": self.max_tip_speed,
        })
    }
}

/// Runs the command.
pub fn run(a: Args) -> Result<()> {
    let params = a.wind.params()?;
    let json_out = a.json.as_deref().map(Output::check).transpose()?;
    keep_stdout_for(json_out.iter())?;
    let tree = a.tree.tree(a.simplify)?;
    if !(a.seconds.is_finite() && a.seconds > 0.0) {
        bail!("--seconds {}: must be a positive number", a.seconds);
    }
    let steps_f = (a.seconds / params.dt).round();
    if steps_f > MAX_STEPS {
        bail!(
            "--seconds {} at --dt {} is {steps_f} steps, over the limit of {MAX_STEPS}",
            a.seconds,
            params.dt
        );
    }
    let steps = (steps_f as u64).max(1);
    let grown = crate::source::grow(&tree)?;
    let mut sim = grown.simulate(&params)?;
    println!(
        "tree:     {} ({} iterations), {} nodes",
        grown.name(),
        grown.iterations,
        grown.skeleton().len()
    );
    match params.model {
        WindModel::Tp3 => println!(
            "model:    tp3, dt {} s, damping {}, stiffness {}, wind x{} turned {} rad, gravity x{}",
            params.dt,
            params.damping,
            params.stiffness,
            params.wind_scale,
            params.wind_direction,
            params.gravity_scale
        ),
        _ => println!(
            "model:    physical, dt {} s, {} m tree ({:.4} m per unit, {:.1} kg), wind {} m/s {} turned {} rad, gravity x{}",
            params.dt,
            params.tree_size,
            sim.scale().unwrap_or(1.0),
            grown.skeleton().roots().map(|r| sim.mass(r)).sum::<f64>(),
            params.wind_speed,
            if params.gusts { "gusty" } else { "steady" },
            params.wind_direction,
            params.gravity_scale
        ),
    }
    println!("second  max_length_error  max_p0_gap  max_bend_deg  max_sway_deg  max_tip_speed");
    let mut seconds: Vec<Second> = Vec::new();
    let mut current = Second {
        second: 1,
        ..Second::default()
    };
    let mut before: Vec<DVec3> = Vec::new();
    let mut after: Vec<DVec3> = Vec::new();
    sim.tips_into(&mut before);
    let mut progress = Progress::new();
    let mut step_time = 0f64;
    let flush = |s: &Second| {
        println!(
            "{:>6}  {:>16.3e}  {:>10.3e}  {:>12.4}  {:>12.4}  {:>13.5}",
            s.second,
            s.max_length_error,
            s.max_p0_gap,
            s.max_bend_degrees,
            s.max_sway_degrees,
            s.max_tip_speed
        );
    };
    for i in 0..steps {
        let t0 = Instant::now();
        if let Err(e) = sim.step() {
            progress.finish();
            return Err(e).context(format!("simulating {}", grown.name()));
        }
        step_time += t0.elapsed().as_secs_f64();
        sim.tips_into(&mut after);
        let speed = after
            .iter()
            .zip(&before)
            .map(|(p, q)| (*p - *q).length())
            .fold(0.0, f64::max)
            / params.dt;
        std::mem::swap(&mut before, &mut after);
        let m = sim.measure();
        current.max_length_error = current.max_length_error.max(m.max_length_error);
        current.max_p0_gap = current.max_p0_gap.max(m.max_p0_gap);
        current.max_bend_degrees = current.max_bend_degrees.max(m.max_bend_degrees);
        current.max_sway_degrees = current.max_sway_degrees.max(m.max_sway_degrees);
        current.max_tip_speed = current.max_tip_speed.max(speed);
        // A second ends when simulated time reaches it (or at the last step).
        let done = i + 1 == steps;
        if sim.time() >= current.second as f64 - 1e-9 || done {
            flush(&current);
            seconds.push(current);
            current = Second {
                second: current.second + 1,
                ..Second::default()
            };
        }
        if i % 64 == 0 {
            progress.update(&format!("simulating: step {i}/{steps}"));
        }
    }
    progress.finish();
    let per_step = step_time / steps as f64;
    println!(
        "steps:    {steps} ({:.4} simulated s), {:.4} ms per step, {:.1} M node-steps/s",
        sim.time(),
        per_step * 1e3,
        grown.skeleton().len() as f64 / per_step / 1e6
    );
    if let Some(out) = &json_out {
        let doc = serde_json::json!({
            "tree": {
                "grammar": grown.name(),
                "iterations": grown.iterations,
                "nodes": grown.skeleton().len(),
            },
            "params": params,
            "steps": steps,
            "ms_per_step": per_step * 1e3,
            "seconds": seconds.iter().map(|s| s.to_json()).collect::<Vec<_>>(),
        });
        write_one(out, |w| Ok(serde_json::to_writer_pretty(w, &doc)?))?;
        println!("wrote {}", out.path().display());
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

    fn args(line: &[&str]) -> Args {
        Cli::try_parse_from(std::iter::once("simulate").chain(line.iter().copied()))
            .unwrap()
            .args
    }

    #[test]
    fn writes_per_second_statistics() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("s.json");
        let o = out.to_str().unwrap();
        run(args(&[
            "small-tree",
            "-n",
            "4",
            "--wind-model",
            "tp3",
            "--simplify",
            "--seconds",
            "3",
            "--json",
            o,
        ]))
        .unwrap();
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
        let seconds = v["seconds"].as_array().unwrap();
        assert_eq!(seconds.len(), 3);
        for (i, s) in seconds.iter().enumerate() {
            assert_eq!(s["second"], i as u64 + 1);
            assert!(s["max_length_error"].as_f64().unwrap() < 1e-9);
            assert!(s["max_p0_gap"].as_f64().unwrap() < 1e-5);
            let bend = s["max_bend_degrees"].as_f64().unwrap();
            assert!(bend > 0.1 && bend < 90.0, "{bend}");
            assert!(s["max_tip_speed"].as_f64().unwrap() > 0.0);
        }
        assert_eq!(v["steps"], 300);
        assert_eq!(v["tree"]["nodes"], 111);
    }

    #[test]
    fn bad_options_are_errors_and_write_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("s.json");
        let o = out.to_str().unwrap();
        for bad in [
            &["tiny-tree", "--dt", "0", "--json", o][..],
            &["tiny-tree", "--damping", "2", "--json", o],
            &["tiny-tree", "--stiffness", "nan", "--json", o],
            &["tiny-tree", "--seconds", "-1", "--json", o],
            &["tiny-tree", "--seconds", "1e9", "--json", o],
            &["no-such-tree", "--json", o],
        ] {
            let e = run(args(bad)).unwrap_err();
            assert!(!format!("{e:#}").is_empty());
            assert!(!out.exists(), "{bad:?}");
        }
        let e = run(args(&["tiny-tree", "--damping", "2"])).unwrap_err();
        assert!(format!("{e:#}").contains("damping"), "{e:#}");
    }

    #[derive(Parser)]
    struct AnimateCli {
        #[command(flatten)]
        args: AnimateArgs,
    }

    fn animate(line: &[&str]) -> AnimateArgs {
        AnimateCli::try_parse_from(std::iter::once("generate").chain(line.iter().copied()))
            .unwrap()
            .args
    }

    #[test]
    fn animate_options_are_checked_by_flag() {
        assert!(animate(&[]).options(true).unwrap().is_none());
        let (p, o) = animate(&["--animate", "2", "--fps", "24"])
            .options(true)
            .unwrap()
            .unwrap();
        assert_eq!((p.dt, o.seconds, o.fps), (0.01, 2.0, 24.0));
        for (line, flag) in [
            (&["--animate", "-1"][..], "--animate"),
            (&["--animate", "1", "--fps", "500"], "--fps"),
            (&["--animate", "1", "--dt", "0"], "dt"),
        ] {
            let e = animate(line).options(true).unwrap_err();
            assert!(format!("{e:#}").contains(flag), "{e:#}");
        }
        assert!(animate(&["--animate", "1"]).options(false).is_err());
        assert!(AnimateCli::try_parse_from(["generate", "--fps", "20"]).is_err());
        let e = animate(&["--animate", "1"])
            .check_skeleton(70_000)
            .unwrap_err();
        assert!(format!("{e:#}").contains("65536"), "{e:#}");
    }

    #[test]
    fn animate_writes_a_skinned_glb() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("a.glb");
        let grown = sylva::Tree::from_preset("small-tree")
            .unwrap()
            .iterations(4)
            .grow()
            .unwrap();
        let tree = grown.mesh(&sylva::MeshOptions::default()).unwrap();
        let mut outputs = Outputs::new();
        let line = animate(&["--animate", "0.5", "--fps", "10"])
            .write(
                &mut outputs,
                &Output::check(&out).unwrap(),
                &grown,
                &tree,
                None,
                sylva::export::Compression::None,
                None,
            )
            .unwrap();
        outputs.commit().unwrap();
        assert!(line.contains("6 frames"), "{line}");
        let bytes = std::fs::read(&out).unwrap();
        assert_eq!(&bytes[0..4], b"glTF");
    }
}
