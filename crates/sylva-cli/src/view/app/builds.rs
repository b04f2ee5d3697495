//! The builds part: jobs sent to the worker, the tree on screen, the last
//! build's error, and the 3D view's vertex budget (lowered by itself when
//! frames are bound by their vertices, so a big tree is shown with less
//! detail rather than freezing the view).

use super::ViewerApp;
use crate::view::core::motion::WindThread;
use crate::view::core::params::ViewModel;
use crate::view::core::worker::{Built, Failure, Job, Message, Worker};
use eframe::egui;
use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::time::Instant;

/// The first vertex budget on a software adapter (llvmpipe on the 2-core
/// development VM draws this many skinned, shadowed vertices in about 0.7 s
/// at a third of a 1280 x 800 window's resolution; D2's tree has 30,000).
pub const SOFTWARE_VERTEX_BUDGET: u64 = 60_000;
/// The first vertex budget on a GPU.
pub const GPU_VERTEX_BUDGET: u64 = 20_000_000;
/// The budget is never lowered below this.
pub const MIN_VERTEX_BUDGET: u64 = 20_000;

/// Trees asked for and the one on screen.
pub struct Builds {
    worker: Worker,
    last_key: Option<u64>,
    next_id: u64,
    /// The newest job sent, and when.
    pub pending: Option<(u64, Instant)>,
    /// The last build's error.
    pub error: Option<Failure>,
    /// The tree on screen.
    pub built: Option<Built>,
    /// Frame the next tree (a preset or file was opened).
    pub frame_next: bool,
    /// Keep the camera for the next tree (a scene was picked: its camera is the scene's).
    pub scene_camera: bool,
    /// Most vertices the 3D view draws interactively.
    pub vertex_budget: u64,
    /// Most vertices the window's device holds in one buffer.
    max_vertices: u64,
}

impl Builds {
    /// The worker thread (it wakes `ctx` after each message).
    pub fn new(ctx: &egui::Context, max_vertices: u64, software: bool) -> Builds {
        let wake = ctx.clone();
        Builds {
            worker: Worker::start(move || wake.request_repaint()),
            last_key: None,
            next_id: 1,
            pending: None,
            error: None,
            built: None,
            frame_next: false,
            scene_camera: false,
            vertex_budget: if software {
                SOFTWARE_VERTEX_BUDGET
            } else {
                GPU_VERTEX_BUDGET
            },
            max_vertices,
        }
    }

    /// The running job's progress message, once it has run a while.
    pub fn progress(&self) -> Option<(f64, String)> {
        let (id, since) = self.pending?;
        let t = since.elapsed().as_secs_f64();
        (t > 0.15).then(|| {
            let msg = self.worker.progress().filter(|p| p.id == id);
            (t, msg.map_or("building...".to_string(), |p| p.message))
        })
    }

    /// The frame was slow even at the lowest resolution: draw fewer vertices
    /// (half of what is shown). Returns whether the budget went down.
    pub fn lower_budget(&mut self) -> bool {
        let Some(b) = &self.built else { return false };
        // Nothing to lower: lines, or a mesh at the least detail already.
        let lowest = b.detail.is_some_and(|d| {
            d.shown.lower().is_none() && (b.trees.len() > 1 || d.cut.is_some_and(|c| c.least))
        });
        if b.content.mesh.is_none() || lowest || self.vertex_budget <= MIN_VERTEX_BUDGET {
            return false;
        }
        let next = (b.vertices / 2).clamp(MIN_VERTEX_BUDGET, self.vertex_budget);
        let lowered = next < self.vertex_budget;
        self.vertex_budget = next;
        lowered
    }
}

impl ViewerApp {
    /// Sends a job when the tree's parameters changed.
    pub(super) fn maybe_submit(&mut self) {
        let Some(parsed) = &self.editor.parsed else {
            return;
        };
        let key = {
            let mut k = self.params.clone();
            k.text = String::new();
            k.wind = Default::default();
            let mut h = DefaultHasher::new();
            self.editor.parsed_hash.hash(&mut h);
            self.builds.vertex_budget.hash(&mut h);
            serde_json::to_string(&k).unwrap_or_default().hash(&mut h);
            h.finish()
        };
        let b = &mut self.builds;
        if b.last_key == Some(key) {
            return;
        }
        b.last_key = Some(key);
        let id = b.next_id;
        b.next_id += 1;
        b.worker.submit(Job {
            id,
            grammar: parsed.clone(),
            spec: self.params.spec(parsed),
            seed: self.params.seed,
            max_vertices: b.max_vertices,
            vertex_budget: b.vertex_budget,
            lods: self.params.lod,
        });
        b.pending = Some((id, Instant::now()));
    }

    /// Takes the worker's answers: installs the newest tree, drops stale ones.
    pub(super) fn poll_worker(&mut self) {
        while let Some(msg) = self.builds.worker.poll() {
            let latest = self.builds.pending.map(|p| p.0);
            match msg {
                Message::Done(b) if Some(b.id) == latest => {
                    self.builds.pending = None;
                    self.install(*b);
                }
                Message::Failed { id, error } if Some(id) == latest => {
                    self.builds.pending = None;
                    self.log(&format!(
                        "build failed: {error} (keeping the last good tree)"
                    ));
                    if let Failure::StrayPop { position, .. } = &error {
                        self.trace_stray(*position);
                    }
                    self.builds.error = Some(error);
                }
                Message::Done(b) => self.log(&format!("dropped stale tree {}", b.id)),
                Message::Failed { .. } => {}
            }
        }
    }

    /// Shows a built tree and sets up its wind.
    fn install(&mut self, b: Built) {
        self.builds.error = None;
        self.editor.stray = None;
        let model = ViewModel::of_scene(&b.spec);
        // A new tree starts at rest.
        self.wind.motion = None;
        self.wind.error = None;
        if model.animatable() {
            let wake = self.egui_ctx.clone();
            let w = self.params.wind;
            match WindThread::start(&b.trees, model.has_mesh(), w.sim_params(), move || {
                wake.request_repaint()
            }) {
                Ok(mut m) => {
                    m.set(w.sim_params(), w.playing, w.time_scale);
                    self.wind.motion = Some(m);
                    self.log(&format!("wind model {}", w.model.name()));
                }
                Err(e) => self.wind.error = Some(e),
            }
        }
        self.log(&format!(
            "tree {}: seed {} nodes {} (raw {}) vertices {} triangles {} fingerprint {:016x} in {:.1} ms{}",
            b.id,
            self.params.seed,
            b.nodes,
            b.raw_nodes,
            b.vertices,
            b.triangles,
            b.fingerprint,
            (b.times.rewrite + b.times.turtle + b.times.simplify + b.times.mesh).as_secs_f64() * 1e3,
            match &b.detail {
                Some(d) => format!(
                    " (less detail: {} of {}{})",
                    d.shown.describe(),
                    d.asked.describe(),
                    d.cut.map_or(String::new(), |c| format!(
                        ", {} branches kept, none dropped thicker than {:.4}",
                        c.branches, c.radius
                    ))
                ),
                None => String::new(),
            }
        ));
        // Re-frame when the tree's size changed a lot (alpha 2 would put
        // the camera inside the trunk) or when a preset or file was opened.
        let resized = self.builds.built.as_ref().is_some_and(|old| {
            let size = |b: &Built| (b.bounds.1 - b.bounds.0).length().max(1e-3);
            let ratio = size(&b) / size(old);
            !(0.6..=1.6).contains(&ratio)
        });
        let same_tree = self
            .builds
            .built
            .as_ref()
            .is_some_and(|old| old.fingerprint == b.fingerprint);
        self.view.set_scene(&b);
        self.builds.built = Some(b);
        let scene_camera = std::mem::take(&mut self.builds.scene_camera);
        if self.builds.frame_next || (resized && !same_tree && !scene_camera) {
            self.builds.frame_next = false;
            self.frame_tree();
        }
    }
}
