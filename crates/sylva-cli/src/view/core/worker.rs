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
use sylva::lsystem::Grammar;
use sylva::pipeline::Event;
use sylva::scene::{GrownTree, SceneContent, SceneSpec};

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
    /// Layout, view, growing and mesh options (iterations, mode, seed,
    /// simplification, divisions, leaves).
    pub spec: SceneSpec,
    /// Seed of the stochastic rules and the leaves.
    pub seed: u64,
    /// Most mesh vertices (bark and leaves): what the GPU's buffers can hold.
    pub max_vertices: u64,
    /// Most vertices the 3D view draws interactively: a bigger mesh is
    /// shown with less detail (see [`Detail`]); exports keep full detail.
    pub vertex_budget: u64,
    /// Also make the levels of detail ([`Built::lods`]).
    pub lods: bool,
}

/// The mesh detail: divisions and leaves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Level {
    /// Hermite samples per branch.
    pub length_divisions: u32,
    /// Points per ring / cylinder sides.
    pub radial_divisions: u32,
    /// Leaves per leafy branch.
    pub leaves_density: u32,
}

impl Level {
    /// The level of `opts`.
    pub fn of(opts: &sylva::mesh::MeshOptions) -> Level {
        Level {
            length_divisions: opts.length_divisions,
            radial_divisions: opts.radial_divisions,
            leaves_density: opts.leaves_density,
        }
    }

    /// `opts` at this level.
    pub fn apply(self, opts: &mut sylva::mesh::MeshOptions) {
        opts.length_divisions = self.length_divisions;
        opts.radial_divisions = self.radial_divisions;
        opts.leaves_density = self.leaves_density;
    }

    /// One step less detail: fewer length divisions first (they multiply
    /// everything), then fewer sides, then fewer leaves; `None` at the least.
    pub fn lower(self) -> Option<Level> {
        let mut l = self;
        if l.length_divisions > 1 {
            l.length_divisions = (l.length_divisions / 2).max(1);
        } else if l.radial_divisions > 3 {
            l.radial_divisions = (l.radial_divisions * 2 / 3).max(3);
        } else if l.leaves_density > 1 {
            l.leaves_density /= 2;
        } else if l.leaves_density == 1 {
            l.leaves_density = 0;
        } else {
            return None;
        }
        Some(l)
    }

    /// In words: `L 4, R 8, leaves 4`.
    pub fn describe(self) -> String {
        format!(
            "L {}, R {}, leaves {}",
            self.length_divisions, self.radial_divisions, self.leaves_density
        )
    }
}

/// A mesh shown with less detail than asked, to keep the view interactive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detail {
    /// What the panel asks for.
    pub asked: Level,
    /// Its vertices.
    pub asked_vertices: u64,
    /// What is shown.
    pub shown: Level,
    /// The budget it had to fit.
    pub budget: u64,
    /// Thin branches dropped, when the least detail was still over the budget.
    pub cut: Option<Cut>,
}

/// Branches the view dropped to fit its budget ([`sylva::mesh::lod::fit_bark`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cut {
    /// The base radius of the thickest branch dropped with its subtree.
    pub radius: f32,
    /// Branches kept.
    pub branches: u64,
    /// Only the roots' branches are left: nothing more can go.
    pub least: bool,
}

/// Coarser levels the 3D view switches to after the full mesh.
pub const LOD_LEVELS: u32 = 2;

/// A tree's levels of detail for the 3D view.
#[derive(Clone, Debug)]
pub struct Lods {
    /// Levels 1, 2, ... (level 0 is the scene's mesh).
    pub levels: Vec<sylva::mesh::TreeMesh>,
    /// The last level's cards and views (its atlas is drawn on the 3D view's GPU).
    pub impostor: sylva::mesh::lod::Impostor,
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
    /// What to draw at rest (shared with the 3D view's thread).
    pub content: Arc<SceneContent>,
    /// Set when the mesh is shown with less detail than asked.
    pub detail: Option<Detail>,
    /// The coarser levels of the shown mesh ([`LOD_LEVELS`] of them) and
    /// its impostor's cards, when the job asked and the scene is one mesh.
    pub lods: Option<Lods>,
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

/// Why a build failed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Failure {
    /// A newer job superseded it.
    Cancelled,
    /// The rewritten string pops an empty stack at this symbol (the turtle's
    /// error; the editor traces it back to the text).
    StrayPop {
        /// 0-based position in the rewritten string.
        position: usize,
        /// The whole message.
        message: String,
    },
    /// Anything else, in words (what and where, and a hint where one helps).
    Other(String),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Cancelled => f.write_str("cancelled"),
            Failure::StrayPop { message, .. } | Failure::Other(message) => f.write_str(message),
        }
    }
}

impl From<sylva::Error> for Failure {
    fn from(e: sylva::Error) -> Failure {
        let limit_hint = matches!(e, sylva::Error::Rewrite { .. } | sylva::Error::Mesh { .. })
            || matches!(
                &e,
                sylva::Error::Turtle {
                    source: sylva::turtle::TurtleError::TooManyNodes { .. },
                    ..
                }
            );
        let stray = match &e {
            sylva::Error::Turtle {
                source: sylva::turtle::TurtleError::UnmatchedPop { position },
                ..
            } => Some(*position),
            _ => None,
        };
        let message = match e {
            sylva::Error::Cancelled => return Failure::Cancelled,
            e => format!("{:#}", anyhow::Error::from(e)),
        };
        match stray {
            Some(position) => Failure::StrayPop { position, message },
            None if limit_hint => Failure::Other(format!(
                "{message}. Hint: fewer iterations, or tick simplify (fewer nodes), or fewer divisions and leaves"
            )),
            None => Failure::Other(message),
        }
    }
}

/// A message from the worker.
#[derive(Debug)]
pub enum Message {
    /// The job's tree.
    Done(Box<Built>),
    /// The job failed.
    Failed {
        /// Job id.
        id: u64,
        /// Why.
        error: Failure,
    },
}

/// The most detailed level at or below `asked` whose mesh of `tree` fits
/// `budget` vertices, with the asked level's vertex count.
fn fit_detail(tree: &sylva::Grown, opts: &sylva::mesh::MeshOptions, budget: u64) -> (Level, u64) {
    let count = |o: &sylva::mesh::MeshOptions| {
        let c = tree.mesh_counts(o);
        c.bark_vertices + c.leaf_vertices
    };
    let asked = count(opts);
    let mut level = Level::of(opts);
    let mut o = *opts;
    while count(&o) > budget {
        match level.lower() {
            Some(l) => {
                level = l;
                level.apply(&mut o);
            }
            None => break,
        }
    }
    (level, asked)
}

/// Runs every stage of `job` through the pipeline; `alive()` false means a
/// newer job exists (the build is then cancelled at its next report).
pub fn build(
    job: &Job,
    alive: &dyn Fn() -> bool,
    progress: &mut dyn FnMut(String, Option<f32>),
) -> Result<Built, Failure> {
    let mut spec = job.spec.clone();
    spec.grow.max_symbols = spec.grow.max_symbols.min(VIEW_MAX_SYMBOLS);
    spec.grow.max_nodes = spec.grow.max_nodes.min(VIEW_MAX_NODES);
    spec.mesh.max_vertices = job.max_vertices.min(VIEW_MAX_VERTICES);
    let mut observer = |e: &Event| {
        progress(e.to_string(), Some(e.fraction()));
        alive()
    };
    let trees = spec.grow_grammar(&job.grammar, job.seed, &mut observer)?;
    if trees.iter().all(|t| t.tree.skeleton().is_empty()) {
        return Err(sylva::Error::NoBranch {
            grammar: job.grammar.name.clone(),
        }
        .into());
    }
    let t = Instant::now();
    let mut detail = None;
    let mut shown = spec.clone();
    if let (sylva::scene::View::Mesh, Some(first)) = (spec.view, trees.first()) {
        let (level, asked_vertices) = fit_detail(&first.tree, &spec.mesh, job.vertex_budget);
        if level != Level::of(&spec.mesh) {
            level.apply(&mut shown.mesh);
            detail = Some(Detail {
                asked: Level::of(&spec.mesh),
                asked_vertices,
                shown: level,
                budget: job.vertex_budget,
                cut: None,
            });
        }
    }
    let mut content = shown.content_with(&trees, job.seed, &mut observer)?;
    // The least detail still over the budget: drop the thinnest branches
    // (one tree at the origin; a row of trees keeps the least detail).
    if let (Some(d), Some(mesh), [tree]) = (&mut detail, &mut content.mesh, &trees[..]) {
        let over = (mesh.bark.vertex_count() + mesh.leaves.vertex_count()) as u64 > d.budget;
        if over && tree.offset == Vec3::ZERO {
            let sk = tree.tree.skeleton();
            let room = d.budget.saturating_sub(mesh.leaves.vertex_count() as u64);
            let (bark, radius, branches) =
                sylva::mesh::lod::fit_bark(sk, tree.tree.alpha(), &shown.mesh, room).map_err(
                    |source| sylva::Error::Mesh {
                        grammar: job.grammar.name.clone(),
                        source,
                    },
                )?;
            let roots = sk.nodes.iter().filter(|n| n.parent.is_none()).count() as u64;
            mesh.bark = bark;
            d.cut = Some(Cut {
                radius,
                branches,
                least: branches <= roots,
            });
        }
    }
    let lods = match (&content.mesh, &trees[..]) {
        (Some(full), [tree]) if job.lods && tree.offset == Vec3::ZERO => {
            let levels = tree
                .tree
                .lods(full, &shown.mesh, LOD_LEVELS, &mut observer)?
                .levels
                .into_iter()
                .map(|l| l.mesh)
                .collect();
            Some(Lods {
                levels,
                impostor: tree.tree.impostor(full),
            })
        }
        _ => None,
    };
    let mut times = StageTimes::default();
    for t in &trees {
        let s = t.tree.times;
        times.rewrite += s.rewrite;
        times.turtle += s.turtle;
        times.simplify += s.simplify.unwrap_or_default();
    }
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
        spec,
        detail,
        lods,
        raw_nodes: trees.iter().map(|t| t.tree.raw.len()).sum(),
        nodes: trees.iter().map(|t| t.tree.skeleton().len()).sum(),
        symbols: trees.iter().map(|t| t.tree.string.symbols).sum(),
        fingerprint: fingerprint(&trees),
        trees,
        content: Arc::new(content),
        vertices,
        triangles,
        segments,
        times,
        bounds,
    })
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
        let s = t.tree.skeleton().stats();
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
        for n in &t.tree.skeleton().nodes {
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
            .spawn(move || {
                super::stats::lower_priority();
                worker_loop(job_rx, result_tx, l, p, wake)
            })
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
            Err(Failure::Cancelled) => continue,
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
    use crate::view::core::params::{Params, ViewModel};
    use crate::view::core::text::Key;
    use sylva::scene::SceneId;

    pub(crate) fn job(p: &Params, id: u64) -> Job {
        let g = p.parse().unwrap();
        Job {
            id,
            spec: p.spec(&g),
            grammar: g,
            seed: p.seed,
            max_vertices: VIEW_MAX_VERTICES,
            vertex_budget: u64::MAX,
            lods: p.lod,
        }
    }

    fn with_iterations(mut p: Params, n: u32) -> Params {
        assert!(p.set_text_value(Key::Iterations, &n.to_string()));
        p
    }

    #[test]
    fn builds_every_scene_with_its_numbers() {
        for id in SceneId::ALL {
            let p = Params::of_scene(id);
            let n = p.parse().unwrap().iterations.min(6); // keep the test fast
            let p = with_iterations(p, n);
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
            assert_eq!(b.detail, None);
        }
    }

    #[test]
    fn a_job_asking_for_levels_gets_coarser_ones_and_an_impostor() {
        let mut p = Params::of_scene(SceneId::C2);
        p.lod = true;
        let job = job(&p, 1);
        let b = build(&job, &|| true, &mut |_, _| {}).unwrap();
        let l = b.lods.expect("levels");
        assert_eq!(l.levels.len(), LOD_LEVELS as usize);
        let mut before = b.triangles;
        for m in &l.levels {
            let t = (m.bark.triangle_count() + m.leaves.triangle_count()) as u64;
            assert!(t * 4 <= before, "{t} after {before}");
            before = t;
        }
        assert_eq!(l.impostor.mesh.triangle_count(), 16);
        let without = build(&Job { lods: false, ..job }, &|| true, &mut |_, _| {}).unwrap();
        assert!(without.lods.is_none());
    }

    #[test]
    fn a_mesh_over_the_budget_is_shown_with_less_detail() {
        let p = Params::of_scene(SceneId::C2);
        let full = build(&job(&p, 1), &|| true, &mut |_, _| {}).unwrap();
        let mut j = job(&p, 2);
        j.vertex_budget = full.vertices / 4;
        let small = build(&j, &|| true, &mut |_, _| {}).unwrap();
        let d = small.detail.expect("reduced");
        assert!(
            small.vertices <= j.vertex_budget,
            "{} > {}",
            small.vertices,
            j.vertex_budget
        );
        assert_eq!(d.asked_vertices, full.vertices);
        assert_eq!(d.asked, Level::of(&p.spec(&p.parse().unwrap()).mesh));
        assert_ne!(d.shown, d.asked);
        assert_eq!(small.fingerprint, full.fingerprint, "the same tree");
        // The levels go down to one ring of three sides and no leaves.
        let mut l = d.asked;
        while let Some(next) = l.lower() {
            l = next;
        }
        assert_eq!(l.describe(), "L 1, R 3, leaves 0");
        assert_eq!(d.cut, None, "divisions and leaves were enough");
        // Under the least detail's count, the thinnest branches go.
        j.vertex_budget = full.vertices / 100;
        let cut = build(&j, &|| true, &mut |_, _| {}).unwrap();
        let c = cut.detail.and_then(|d| d.cut).expect("branches cut");
        assert!(cut.vertices <= j.vertex_budget, "{}", cut.vertices);
        assert!(c.radius > 0.0 && (c.branches as usize) < cut.nodes && !c.least);
    }

    #[test]
    fn seeds_change_stochastic_trees_only() {
        let mut p = with_iterations(Params::of_scene(SceneId::B2), 5);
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
            Failure::Cancelled
        );
        let mut big = with_iterations(Params::of_scene(SceneId::A1), 40); // far over the growth limit
        big.model = ViewModel::Skeleton;
        let e = build(&job(&big, 1), &|| true, &mut |_, _| {})
            .unwrap_err()
            .to_string();
        assert!(e.contains("growth limit"), "{e}");
        assert!(e.contains("Hint: fewer iterations"), "{e}");
        let mut empty = Params::of_scene(SceneId::A1);
        empty.text = "axiom: +-\n".into();
        let e = build(&job(&empty, 1), &|| true, &mut |_, _| {})
            .unwrap_err()
            .to_string();
        assert!(e.contains("no branch"), "{e}");
        let mut stray = Params::of_scene(SceneId::A1);
        // An unbalanced successor (`B -> F]`) leaves the axiom's stray `]`
        // to the turtle (the parser finds it only when every successor is balanced).
        stray.text = "axiom: F]A\nA -> FA\nB -> F]\niterations: 2\n".into();
        match build(&job(&stray, 1), &|| true, &mut |_, _| {}).unwrap_err() {
            Failure::StrayPop { position, .. } => assert_eq!(position, 1),
            e => panic!("{e:?}"),
        }
    }

    #[test]
    fn the_worker_thread_answers_the_newest_job() {
        let w = Worker::start(|| {});
        let p = with_iterations(Params::of_scene(SceneId::A1), 4);
        w.submit(job(&p, 1));
        let p = with_iterations(p, 5);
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
