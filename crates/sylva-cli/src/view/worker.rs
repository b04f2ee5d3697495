//! Tree generation off the UI thread. The UI sends a [`Job`] (a grammar and
//! a scene description); one worker thread runs the stages (rewrite, turtle,
//! simplify, mesh or drawables) and sends back a [`Built`] tree. Only the
//! newest job matters: older queued jobs are skipped, a running one is
//! cancelled at its next progress report, and the UI drops any result whose
//! id is not the latest it asked for.

use glam::Vec3;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use sylva::lsystem::{self, Grammar, Mode, RewriteError, RewriteOptions};
use sylva::mesh::MeshOptions;
use sylva::scene::{self, GrownTree, Model, SceneContent, SceneSpec};
use sylva::turtle;

/// The viewer's growth limit: the most symbols one iteration may produce.
pub const VIEW_MAX_SYMBOLS: u64 = 60_000_000;
/// The viewer's limit on skeleton nodes.
pub const VIEW_MAX_NODES: usize = 4_000_000;
/// The viewer's limit on mesh vertices (bark and leaves together).
pub const VIEW_MAX_VERTICES: u64 = 30_000_000;

/// What to build.
#[derive(Clone, Debug)]
pub struct Job {
    /// Increasing id; results carry it back.
    pub id: u64,
    /// The grammar, with the sliders' parameters.
    pub grammar: Grammar,
    /// Layout, model, divisions, leaves (iterations, mode and simplification too).
    pub spec: SceneSpec,
    /// Seed of the stochastic rules and the leaves.
    pub seed: u64,
    /// Simplification threshold, radians (when `spec.simplify`).
    pub threshold: f32,
    /// Most mesh vertices (bark and leaves): what the GPU's buffers can hold.
    pub max_vertices: u64,
}

/// Time spent in each stage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Rewriting.
    pub rewrite: Duration,
    /// Turtle.
    pub turtle: Duration,
    /// Simplification.
    pub simplify: Duration,
    /// Mesh or drawables.
    pub mesh: Duration,
}

/// A tree ready to upload.
#[derive(Clone, Debug)]
pub struct Built {
    /// The job it answers.
    pub id: u64,
    /// The description it was built for.
    pub spec: SceneSpec,
    /// The grown trees (A2 has ten).
    pub trees: Vec<GrownTree>,
    /// What to draw at rest.
    pub content: SceneContent,
    /// Symbols in the final string (all trees).
    pub symbols: u64,
    /// Nodes as the turtle made them (all trees).
    pub raw_nodes: usize,
    /// Nodes shown (after simplification).
    pub nodes: usize,
    /// Mesh vertices (bark + leaves), or line end points.
    pub vertices: u64,
    /// Mesh triangles.
    pub triangles: u64,
    /// Line segments drawn.
    pub segments: u64,
    /// Stage times.
    pub times: StageTimes,
    /// Bounding box of everything drawn at rest.
    pub bounds: (Vec3, Vec3),
    /// A fingerprint of the shown skeletons (tests tell trees apart by it).
    pub fingerprint: u64,
}

/// Progress of the running job, for the UI.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Progress {
    /// Job id.
    pub id: u64,
    /// What is happening, e.g. `rewriting: iteration 7/12, 1.2M symbols`.
    pub message: String,
    /// 0..=1 when known.
    pub fraction: Option<f32>,
}

/// A message from the worker.
#[derive(Debug)]
pub enum Message {
    /// The job's tree.
    Done(Box<Built>),
    /// The job failed (message says why).
    Failed {
        /// Job id.
        id: u64,
        /// Why.
        error: String,
    },
}

/// Why a build stopped.
enum Stop {
    Cancelled,
    Failed(String),
}

/// Runs every stage of `job`; `alive()` false means a newer job exists.
pub fn build(
    job: &Job,
    alive: &dyn Fn() -> bool,
    progress: &mut dyn FnMut(String, Option<f32>),
) -> Result<Built, String> {
    match build_inner(job, alive, progress) {
        Ok(b) => Ok(b),
        Err(Stop::Cancelled) => Err("cancelled".into()),
        Err(Stop::Failed(e)) => Err(e),
    }
}

fn build_inner(
    job: &Job,
    alive: &dyn Fn() -> bool,
    progress: &mut dyn FnMut(String, Option<f32>),
) -> Result<Built, Stop> {
    let spec = &job.spec;
    let g = &job.grammar;
    let mut times = StageTimes::default();
    let params = turtle::TurtleParams {
        max_nodes: VIEW_MAX_NODES,
        ..turtle::TurtleParams::of(g)
    };
    let mut trees = Vec::with_capacity(spec.tree_offsets.len());
    let mut symbols = 0u64;
    let count = spec.tree_offsets.len();
    for (i, &offset) in spec.tree_offsets.iter().enumerate() {
        let mode = if spec.stochastic {
            Mode::Stochastic {
                seed: SceneSpec::tree_seed(job.seed, i),
            }
        } else {
            Mode::Deterministic
        };
        let opts = RewriteOptions {
            iterations: g.iterations,
            mode,
            max_symbols: VIEW_MAX_SYMBOLS,
        };
        let t = Instant::now();
        let iterations = g.iterations.max(1);
        let d = lsystem::derive_with(g, &opts, &mut |it, len| {
            let tree = if count > 1 {
                format!("tree {}/{count}: ", i + 1)
            } else {
                String::new()
            };
            progress(
                format!("{tree}rewriting: iteration {it}/{iterations}, {len} symbols"),
                Some(((i as f32 + it as f32 / iterations as f32) / count as f32) * 0.5),
            );
            alive()
        })
        .map_err(|e| match e {
            RewriteError::Cancelled => Stop::Cancelled,
            e => Stop::Failed(format!("rewriting {}: {e}", g.name)),
        })?;
        times.rewrite += t.elapsed();
        symbols += d.symbols.len() as u64;
        if !alive() {
            return Err(Stop::Cancelled);
        }
        progress(
            format!("turtle: reading {} symbols", d.symbols.len()),
            Some(0.5),
        );
        let t = Instant::now();
        let raw = turtle::interpret(&d.symbols, &params)
            .map_err(|e| Stop::Failed(format!("turtle: {e}")))?;
        drop(d);
        times.turtle += t.elapsed();
        if !alive() {
            return Err(Stop::Cancelled);
        }
        let t = Instant::now();
        let skeleton = if spec.simplify {
            raw.simplified(job.threshold)
        } else {
            raw.clone()
        };
        times.simplify += t.elapsed();
        trees.push(GrownTree {
            offset,
            raw,
            skeleton,
            alpha: g.alpha as f32,
        });
    }
    if trees.iter().all(|t| t.skeleton.is_empty()) {
        return Err(Stop::Failed(format!(
            "{}: the grammar makes no branch (no `F`-like symbol reached the turtle)",
            g.name
        )));
    }
    if !alive() {
        return Err(Stop::Cancelled);
    }
    progress(format!("{}: building", model_name(spec.model)), Some(0.75));
    let t = Instant::now();
    let content = content(spec, &trees, job.seed, job.threshold, job.max_vertices)?;
    times.mesh = t.elapsed();
    let (vertices, triangles) = match &content.mesh {
        Some(m) => (
            (m.bark.vertex_count() + m.leaves.vertex_count()) as u64,
            (m.bark.triangle_count() + m.leaves.triangle_count()) as u64,
        ),
        None => (
            content
                .lines
                .iter()
                .map(|l| 2 * l.segments.len() as u64)
                .sum::<u64>()
                + content
                    .points
                    .iter()
                    .map(|p| p.points.len() as u64)
                    .sum::<u64>(),
            0,
        ),
    };
    let segments = content.lines.iter().map(|l| l.segments.len() as u64).sum();
    let bounds = bounds(&content, &trees);
    Ok(Built {
        id: job.id,
        spec: spec.clone(),
        raw_nodes: trees.iter().map(|t| t.raw.len()).sum(),
        nodes: trees.iter().map(|t| t.skeleton.len()).sum(),
        fingerprint: fingerprint(&trees),
        trees,
        content,
        symbols,
        vertices,
        triangles,
        segments,
        times,
        bounds,
    })
}

fn model_name(m: Model) -> &'static str {
    match m {
        Model::Skeleton => "skeleton",
        Model::Simplification => "simplification",
        Model::Rough => "rough mesh",
        Model::Segments => "sections",
        Model::Hermite => "hermite mesh",
    }
}

/// The drawables of `trees` at rest, as the scene's model shows them.
fn content(
    spec: &SceneSpec,
    trees: &[GrownTree],
    seed: u64,
    threshold: f32,
    max_vertices: u64,
) -> Result<SceneContent, Stop> {
    let mut c = SceneContent::default();
    match spec.model {
        Model::Skeleton => c.lines = scene::skeleton_lines(trees, scene::Color::WHITE),
        Model::Simplification => {
            for t in trees {
                let (mut l, mut p) =
                    scene::simplification_drawables(&t.raw, &t.raw.simplified(threshold));
                for b in &mut l {
                    b.segments.iter_mut().for_each(|s| {
                        s[0] += t.offset;
                        s[1] += t.offset;
                    });
                }
                for b in &mut p {
                    b.points.iter_mut().for_each(|q| *q += t.offset);
                }
                c.lines.extend(l);
                c.points.extend(p);
            }
        }
        Model::Segments => {
            for t in trees {
                let mut l = scene::segments_drawables(
                    &t.skeleton,
                    spec.length_divisions,
                    spec.radial_divisions,
                );
                for b in &mut l {
                    b.segments.iter_mut().for_each(|s| {
                        s[0] += t.offset;
                        s[1] += t.offset;
                    });
                }
                c.lines.extend(l);
            }
        }
        Model::Rough | Model::Hermite => {
            if let Some(t) = trees.first() {
                let opts = MeshOptions {
                    max_vertices: max_vertices.min(VIEW_MAX_VERTICES),
                    ..spec.mesh_options(seed)
                };
                let mesh = sylva::mesh::build(&t.skeleton, t.alpha, &opts)
                    .map_err(|e| Stop::Failed(format!("mesh: {e}")))?;
                c.mesh = Some(mesh);
            }
        }
    }
    Ok(c)
}

/// Bounds of the mesh, or of the trees' skeletons.
fn bounds(c: &SceneContent, trees: &[GrownTree]) -> (Vec3, Vec3) {
    if let Some(m) = &c.mesh {
        let (a, b) = m.bark.bounds();
        if !m.leaves.positions.is_empty() {
            let (c0, c1) = m.leaves.bounds();
            return (a.min(c0), b.max(c1));
        }
        return (a, b);
    }
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for t in trees {
        let s = t.skeleton.stats();
        lo = lo.min(Vec3::from(s.bbox_min) + t.offset);
        hi = hi.max(Vec3::from(s.bbox_max) + t.offset);
    }
    if !lo.is_finite() {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    (lo, hi)
}

/// FNV-1a over the shown skeletons' node end points.
fn fingerprint(trees: &[GrownTree]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for t in trees {
        for n in &t.skeleton.nodes {
            for v in [n.p0, n.p1] {
                for c in v.to_array() {
                    for b in c.to_bits().to_le_bytes() {
                        h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
                    }
                }
            }
        }
    }
    h
}

/// The worker thread and the channels to it.
pub struct Worker {
    jobs: Sender<Job>,
    results: Receiver<Message>,
    latest: Arc<AtomicU64>,
    progress: Arc<Mutex<Option<Progress>>>,
}

impl Worker {
    /// Starts the thread; `wake()` is called after each message or progress report.
    pub fn start(wake: impl Fn() + Send + 'static) -> Worker {
        let (jobs, job_rx) = std::sync::mpsc::channel::<Job>();
        let (result_tx, results) = std::sync::mpsc::channel();
        let latest = Arc::new(AtomicU64::new(0));
        let progress = Arc::new(Mutex::new(None));
        let (l, p) = (latest.clone(), progress.clone());
        std::thread::Builder::new()
            .name("sylva-view-worker".into())
            .spawn(move || worker_loop(job_rx, result_tx, l, p, wake))
            .expect("spawning the viewer's worker thread");
        Worker {
            jobs,
            results,
            latest,
            progress,
        }
    }

    /// Queues `job` (the newest wins).
    pub fn submit(&self, job: Job) {
        self.latest.store(job.id, Ordering::SeqCst);
        let _ = self.jobs.send(job);
    }

    /// The next message, if any.
    pub fn poll(&self) -> Option<Message> {
        self.results.try_recv().ok()
    }

    /// The running job's progress, if any.
    pub fn progress(&self) -> Option<Progress> {
        self.progress.lock().ok().and_then(|p| p.clone())
    }
}

fn worker_loop(
    jobs: Receiver<Job>,
    results: Sender<Message>,
    latest: Arc<AtomicU64>,
    progress: Arc<Mutex<Option<Progress>>>,
    wake: impl Fn(),
) {
    while let Ok(mut job) = jobs.recv() {
        // Skip to the newest queued job.
        while let Ok(newer) = jobs.try_recv() {
            job = newer;
        }
        let id = job.id;
        let alive = || latest.load(Ordering::SeqCst) == id;
        if !alive() {
            continue;
        }
        let mut last_report = Instant::now();
        let mut report = |message: String, fraction: Option<f32>| {
            if last_report.elapsed() > Duration::from_millis(30) {
                last_report = Instant::now();
                if let Ok(mut p) = progress.lock() {
                    *p = Some(Progress {
                        id,
                        message,
                        fraction,
                    });
                }
                wake();
            }
        };
        let out = build(&job, &alive, &mut report);
        if let Ok(mut p) = progress.lock() {
            *p = None;
        }
        let msg = match out {
            Ok(b) => Message::Done(Box::new(b)),
            Err(e) if e == "cancelled" => continue,
            Err(error) => Message::Failed { id, error },
        };
        if results.send(msg).is_err() {
            return;
        }
        wake();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::params::{Params, ViewModel};
    use sylva::scene::SceneId;

    fn job(p: &Params, id: u64) -> Job {
        let g = p.grammar(&p.parse().unwrap()).unwrap();
        Job {
            id,
            grammar: g,
            spec: p.spec(),
            seed: p.seed,
            threshold: p.threshold,
            max_vertices: VIEW_MAX_VERTICES,
        }
    }

    #[test]
    fn builds_every_scene_with_its_numbers() {
        for id in SceneId::ALL {
            let mut p = Params::of_scene(id);
            if p.iterations > 6 {
                p.iterations = 6; // keep the test fast
            }
            let b = build(&job(&p, 7), &|| true, &mut |_, _| {}).unwrap();
            assert_eq!(b.id, 7);
            assert_eq!(
                b.trees.len(),
                id.spec()
                    .tree_offsets
                    .len()
                    .min(if p.model.has_mesh() { 1 } else { 10 })
            );
            assert!(b.nodes > 0 && b.nodes <= b.raw_nodes, "{id:?}");
            assert!(b.vertices > 0, "{id:?}");
            assert_eq!(b.content.mesh.is_some(), p.model.has_mesh(), "{id:?}");
            assert_eq!(b.triangles > 0, p.model.has_mesh(), "{id:?}");
            assert!(b.bounds.1.y > b.bounds.0.y, "{id:?}");
        }
    }

    #[test]
    fn seeds_change_stochastic_trees_only() {
        let mut p = Params::of_scene(SceneId::B2);
        p.iterations = 5;
        let a = build(&job(&p, 1), &|| true, &mut |_, _| {}).unwrap();
        p.seed = 99;
        let b = build(&job(&p, 2), &|| true, &mut |_, _| {}).unwrap();
        assert_ne!(a.fingerprint, b.fingerprint);
        p.stochastic = false;
        let c = build(&job(&p, 3), &|| true, &mut |_, _| {}).unwrap();
        p.seed = 5;
        let d = build(&job(&p, 4), &|| true, &mut |_, _| {}).unwrap();
        assert_eq!(c.fingerprint, d.fingerprint);
    }

    #[test]
    fn a_stale_job_is_cancelled_and_errors_are_reported() {
        let p = Params::of_scene(SceneId::A1);
        assert_eq!(
            build(&job(&p, 1), &|| false, &mut |_, _| {}).unwrap_err(),
            "cancelled"
        );
        let mut big = Params::of_scene(SceneId::A1);
        big.model = ViewModel::Skeleton;
        big.iterations = 40; // far over the growth limit
        let e = build(&job(&big, 1), &|| true, &mut |_, _| {}).unwrap_err();
        assert!(e.contains("growth limit"), "{e}");
        let mut empty = Params::of_scene(SceneId::A1);
        empty.text = "axiom: +-\n".into();
        let e = build(&job(&empty, 1), &|| true, &mut |_, _| {}).unwrap_err();
        assert!(e.contains("no branch"), "{e}");
    }

    #[test]
    fn the_worker_thread_answers_the_newest_job() {
        let w = Worker::start(|| {});
        let mut p = Params::of_scene(SceneId::A1);
        p.iterations = 4;
        w.submit(job(&p, 1));
        p.iterations = 5;
        w.submit(job(&p, 2));
        let deadline = Instant::now() + Duration::from_secs(20);
        let mut last = None;
        while Instant::now() < deadline {
            match w.poll() {
                Some(Message::Done(b)) => {
                    last = Some(b.id);
                    if b.id == 2 {
                        break;
                    }
                }
                Some(Message::Failed { error, .. }) => panic!("{error}"),
                None => std::thread::sleep(Duration::from_millis(5)),
            }
        }
        assert_eq!(last, Some(2));
    }
}
