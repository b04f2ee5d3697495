//! The shown tree in the wind: one `sylva::sim::Sim` per animated tree, the
//! core's fixed-step clock ([`FixedStep`]) following the wall clock times
//! the time scale, and what the renderer needs each frame (the first tree's
//! pose for the skinned mesh, or every tree's current skeleton as lines).

use glam::Vec3;
use sylva::scene::{Color, GrownTree, LineBatch};
use sylva::sim::{FixedStep, Pose, Sim, SimParams};

/// Most simulation steps one advance takes; time beyond is dropped, so a
/// stall never makes the window catch up for seconds.
pub const MAX_STEPS_PER_FRAME: u32 = 50;
/// Longest wall-clock gap between two frames that still moves the tree, seconds.
const MAX_FRAME_GAP: f64 = 0.25;
/// Simulated seconds one press of Step advances (a tenth of a second: a
/// single 0.01 s step is too small to see).
pub const STEP_SECONDS: f64 = 0.1;

/// Animated trees and their clock.
pub struct Motion {
    sims: Vec<(Sim, Vec3)>,
    pose: Pose,
    clock: FixedStep,
}

/// The clock of a new or reset motion.
fn clock() -> FixedStep {
    let mut c = FixedStep::new();
    c.max_steps = MAX_STEPS_PER_FRAME;
    c
}

impl Motion {
    /// The trees at rest (for a mesh only the first tree moves: it is the one skinned).
    pub fn new(trees: &[GrownTree], mesh: bool, params: SimParams) -> Result<Motion, String> {
        let take = if mesh { 1 } else { trees.len() };
        let mut sims = Vec::with_capacity(take);
        for t in trees.iter().take(take) {
            let sim = t
                .tree
                .simulate(&params)
                .map_err(|e| format!("wind: {:#}", anyhow::Error::from(e)))?;
            sims.push((sim, t.offset));
        }
        let n = sims.first().map_or(0, |(s, _)| s.len());
        Ok(Motion {
            sims,
            pose: Pose::rest(n),
            clock: clock(),
        })
    }

    /// Changes the wind, gravity, stiffness or damping; the motion goes on.
    pub fn set_params(&mut self, params: SimParams) -> Result<(), String> {
        for (s, _) in &mut self.sims {
            s.set_params(params).map_err(|e| format!("wind: {e}"))?;
        }
        Ok(())
    }

    /// Simulated seconds since rest.
    pub fn time(&self) -> f64 {
        self.sims.first().map_or(0.0, |(s, _)| s.time())
    }

    /// Steps taken since rest.
    pub fn steps(&self) -> u64 {
        self.sims.first().map_or(0, |(s, _)| s.step_count())
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        for (s, _) in &mut self.sims {
            s.reset();
        }
        self.clock = clock();
    }

    /// One step of `dt`.
    pub fn step_once(&mut self) {
        for (s, _) in &mut self.sims {
            // A diverged simulation stops and keeps why (`Sim::divergence`).
            let _ = s.step();
        }
    }

    /// Moves simulated time on by `wall` seconds times `time_scale`, in whole
    /// steps; returns the steps taken.
    pub fn advance(&mut self, wall: f64, time_scale: f64) -> u64 {
        let Some(((first, _), rest)) = self.sims.split_first_mut() else {
            return 0;
        };
        let wall = if wall.is_finite() {
            wall.clamp(0.0, MAX_FRAME_GAP)
        } else {
            0.0
        };
        // A diverged simulation stops and keeps why (`Sim::divergence`).
        let n = self
            .clock
            .advance(first, wall * time_scale.max(0.0))
            .unwrap_or(0) as u64;
        for (s, _) in rest {
            let _ = s.steps(n);
        }
        n
    }

    /// The first tree's pose (for the skinned mesh).
    pub fn pose(&mut self) -> &Pose {
        if let Some((s, _)) = self.sims.first() {
            s.write_pose(&mut self.pose);
        }
        &self.pose
    }

    /// Every tree's current skeleton, as white lines.
    pub fn lines(&self) -> Vec<LineBatch> {
        self.sims
            .iter()
            .map(|(s, off)| LineBatch {
                segments: s
                    .positions()
                    .into_iter()
                    .map(|(a, b)| [a.as_vec3() + *off, b.as_vec3() + *off])
                    .collect(),
                color: Color::WHITE,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sylva::scene::SceneId;

    #[test]
    fn follows_the_clock_in_whole_steps_and_resets() {
        let trees = SceneId::D1.spec().grow(0).unwrap();
        let mut m = Motion::new(&trees, false, SimParams::tp3()).unwrap();
        assert_eq!(m.advance(0.05, 1.0), 5);
        assert_eq!(m.advance(0.05, 2.0), 10);
        assert_eq!(m.advance(5.0, 1.0), 25, "a long gap counts as 0.25 s");
        assert_eq!(m.advance(0.1, 0.0), 0, "time scale 0 stops time");
        let moved = m.lines();
        assert_ne!(moved, sylva::scene::skeleton_lines(&trees, Color::WHITE));
        m.step_once();
        assert_eq!(m.steps(), 41);
        m.reset();
        assert_eq!(m.steps(), 0);
        assert_eq!(
            m.lines(),
            sylva::scene::skeleton_lines(&trees, Color::WHITE)
        );
        let mut calm = SimParams::tp3();
        calm.wind_scale = 0.0;
        m.set_params(calm).unwrap();
        calm.damping = 7.0;
        assert!(m.set_params(calm).unwrap_err().contains("damping"));
    }

    #[test]
    fn a_mesh_moves_its_first_tree_only() {
        let trees = SceneId::A2.spec().grow(0).unwrap();
        let mut m = Motion::new(&trees, true, SimParams::tp3()).unwrap();
        assert_eq!(m.lines().len(), 1);
        m.advance(0.1, 1.0);
        assert_eq!(m.pose().len(), trees[0].tree.skeleton().len());
    }
}

/// What the wind thread hands the UI: the newest pose or skeleton lines.
pub enum Update {
    /// The first tree's pose (a skinned mesh is shown).
    Pose,
    /// Every tree's current skeleton.
    Lines(Vec<LineBatch>),
}

#[derive(Clone, Copy, PartialEq)]
struct Control {
    params: SimParams,
    playing: bool,
    time_scale: f64,
    resets: u64,
    steps: u64,
    stop: bool,
}

struct Published {
    /// Bumped at each new state.
    version: u64,
    time: f64,
    steps: u64,
    pose: Pose,
    lines: Option<Vec<LineBatch>>,
    error: Option<String>,
    /// CPU seconds the thread spent, and steps it took, since the UI last looked.
    cpu: f64,
    stepped: u64,
}

struct Shared {
    control: std::sync::Mutex<Control>,
    wake: std::sync::Condvar,
    out: std::sync::Mutex<Published>,
}

/// The wind on its own thread: it steps [`Motion`] in real time (times the
/// time scale) and publishes each new state, so the UI thread only uploads
/// the newest pose (or lines) and its frame cost does not grow with the
/// number of simulation steps a slow frame would otherwise pay for.
pub struct WindThread {
    shared: std::sync::Arc<Shared>,
    handle: Option<std::thread::JoinHandle<()>>,
    seen: u64,
    mesh: bool,
    control: Control,
}

impl WindThread {
    /// Starts the wind of `trees` (paused); `wake()` is called after each new state.
    pub fn start(
        trees: &[GrownTree],
        mesh: bool,
        params: SimParams,
        wake: impl Fn() + Send + 'static,
    ) -> Result<WindThread, String> {
        let motion = Motion::new(trees, mesh, params)?;
        let control = Control {
            params,
            playing: false,
            time_scale: 1.0,
            resets: 0,
            steps: 0,
            stop: false,
        };
        let shared = std::sync::Arc::new(Shared {
            control: std::sync::Mutex::new(control),
            wake: std::sync::Condvar::new(),
            out: std::sync::Mutex::new(Published {
                version: 0,
                time: 0.0,
                steps: 0,
                pose: Pose::rest(motion.pose.len()),
                lines: None,
                error: None,
                cpu: 0.0,
                stepped: 0,
            }),
        });
        let s = shared.clone();
        let handle = std::thread::Builder::new()
            .name("sylva-view-wind".into())
            .spawn(move || wind_loop(motion, mesh, s, wake))
            .map_err(|e| format!("wind: cannot start its thread: {e}"))?;
        Ok(WindThread {
            shared,
            handle: Some(handle),
            seen: 0,
            mesh,
            control,
        })
    }

    fn send(&mut self, f: impl FnOnce(&mut Control)) {
        f(&mut self.control);
        if let Ok(mut c) = self.shared.control.lock() {
            *c = self.control;
        }
        self.shared.wake.notify_all();
    }

    /// New wind, gravity, stiffness or damping; plays or pauses; the time scale.
    pub fn set(&mut self, params: SimParams, playing: bool, time_scale: f64) {
        let c = self.control;
        if c.params != params || c.playing != playing || c.time_scale != time_scale {
            self.send(|c| {
                c.params = params;
                c.playing = playing;
                c.time_scale = time_scale;
            });
        }
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.send(|c| c.resets += 1);
    }

    /// `n` steps (the caller pauses).
    pub fn step(&mut self, n: u64) {
        self.send(|c| c.steps += n);
    }

    /// Steps one press of Step takes ([`STEP_SECONDS`] of simulated time).
    pub fn steps_per_press(&self) -> u64 {
        ((STEP_SECONDS / self.control.params.dt).round() as u64).max(1)
    }

    /// Simulated time and steps of the newest state.
    pub fn time_and_steps(&self) -> (f64, u64) {
        self.shared
            .out
            .lock()
            .map_or((0.0, 0), |o| (o.time, o.steps))
    }

    /// The thread's error (bad parameters), if any.
    pub fn error(&self) -> Option<String> {
        self.shared.out.lock().ok().and_then(|o| o.error.clone())
    }

    /// Calls `f` with the newest state when there is one the UI has not seen:
    /// the pose (for a mesh) or the lines. Returns the thread's CPU seconds
    /// and steps since the last call.
    pub fn take(&mut self, f: impl FnOnce(Update, &Pose)) -> Option<(f64, u64)> {
        let mut o = self.shared.out.lock().ok()?;
        if o.version == self.seen {
            return None;
        }
        self.seen = o.version;
        let spent = (o.cpu, o.stepped);
        o.cpu = 0.0;
        o.stepped = 0;
        if self.mesh {
            f(Update::Pose, &o.pose);
        } else if let Some(lines) = o.lines.take() {
            f(Update::Lines(lines), &o.pose);
        }
        Some(spent)
    }
}

impl Drop for WindThread {
    fn drop(&mut self) {
        self.send(|c| c.stop = true);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn wind_loop(mut m: Motion, mesh: bool, s: std::sync::Arc<Shared>, wake: impl Fn()) {
    let mut applied: Option<Control> = None;
    let mut last = std::time::Instant::now();
    loop {
        let c = match s.control.lock() {
            Ok(c) => *c,
            Err(_) => return,
        };
        if c.stop {
            return;
        }
        let cpu0 = super::stats::thread_cpu_seconds().unwrap_or(0.0);
        let mut changed = false;
        let mut error = None;
        let prev = applied.unwrap_or(Control {
            resets: 0,
            steps: 0,
            ..c
        });
        if applied.is_none_or(|a| a.params != c.params) {
            if let Err(e) = m.set_params(c.params) {
                error = Some(e);
            }
        }
        if c.resets != prev.resets {
            m.reset();
            changed = true;
        }
        let mut stepped = 0;
        for _ in prev.steps..c.steps {
            m.step_once();
            stepped += 1;
            changed = true;
        }
        let now = std::time::Instant::now();
        if c.playing && error.is_none() {
            let n = m.advance(now.duration_since(last).as_secs_f64(), c.time_scale);
            stepped += n;
            changed |= n > 0;
        }
        last = now;
        applied = Some(c);
        let first = s.out.lock().is_ok_and(|o| o.version == 0);
        if changed || first || error.is_some() {
            let lines = (!mesh).then(|| m.lines());
            if mesh {
                m.pose();
            }
            let cpu = super::stats::thread_cpu_seconds().unwrap_or(0.0) - cpu0;
            if let Ok(mut o) = s.out.lock() {
                o.version += 1;
                o.time = m.time();
                o.steps = m.steps();
                if mesh {
                    std::mem::swap(&mut o.pose, &mut m.pose);
                }
                if lines.is_some() {
                    o.lines = lines;
                }
                o.error = error;
                o.cpu += cpu;
                o.stepped += stepped;
            }
            wake();
        }
        // Sleep until the next step is due, or until the UI sends something.
        let dt = c.params.dt.clamp(1e-3, 0.05);
        let wait = if c.playing && c.time_scale > 0.0 {
            std::time::Duration::from_secs_f64(dt / c.time_scale.max(0.1))
        } else {
            std::time::Duration::from_millis(250)
        };
        if let Ok(g) = s.control.lock() {
            if *g == c {
                let _ = s.wake.wait_timeout(g, wait);
            }
        }
    }
}

#[cfg(test)]
mod thread_tests {
    use super::*;
    use std::time::{Duration, Instant};
    use sylva::scene::SceneId;

    fn until(mut f: impl FnMut() -> bool) -> bool {
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline {
            if f() {
                return true;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        false
    }

    #[test]
    fn the_wind_thread_plays_steps_resets_and_stops() {
        let trees = SceneId::D1.spec().grow(0).unwrap();
        let mut w = WindThread::start(&trees, false, SimParams::tp3(), || {}).unwrap();
        // The rest state is published first.
        assert!(until(|| w.take(|_, _| {}).is_some()));
        assert_eq!(w.time_and_steps().1, 0);
        w.step(1);
        w.step(1);
        assert!(until(|| w.time_and_steps().1 == 2));
        assert_eq!(w.steps_per_press(), 10, "a press is a tenth of a second");
        let mut lines = None;
        assert!(until(|| {
            w.take(|u, _| {
                if let Update::Lines(l) = u {
                    lines = Some(l)
                }
            });
            lines.is_some()
        }));
        assert_ne!(
            lines.unwrap(),
            sylva::scene::skeleton_lines(&trees, Color::WHITE)
        );
        w.set(SimParams::tp3(), true, 1.0);
        assert!(until(|| w.time_and_steps().1 > 10), "it plays in real time");
        w.set(SimParams::tp3(), false, 1.0);
        w.reset();
        assert!(until(|| w.time_and_steps().1 == 0));
        let mut bad = SimParams::tp3();
        bad.damping = 9.0;
        w.set(bad, true, 1.0);
        assert!(until(|| w.error().is_some_and(|e| e.contains("damping"))));
        drop(w); // joins the thread
    }

    #[test]
    fn a_mesh_gets_poses() {
        let trees = SceneId::D2.spec().grow(0).unwrap();
        let mut w = WindThread::start(&trees, true, SimParams::tp3(), || {}).unwrap();
        w.set(SimParams::tp3(), true, 2.0);
        let n = trees[0].tree.skeleton().len();
        let mut moved = false;
        assert!(until(|| {
            w.take(|u, pose| {
                assert!(matches!(u, Update::Pose));
                assert_eq!(pose.len(), n);
                moved |= pose.rotations.iter().any(|q| q.w < 0.999_999);
            });
            moved
        }));
    }
}
