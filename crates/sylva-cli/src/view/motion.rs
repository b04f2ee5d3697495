//! The shown tree in the wind: one `sylva::sim::Sim` per animated tree, a
//! simulated clock that follows the wall clock times the time scale, and
//! what the renderer needs each frame (the first tree's pose for the
//! skinned mesh, or every tree's current skeleton as lines).

use glam::Vec3;
use sylva::scene::{Color, GrownTree, LineBatch};
use sylva::sim::{Pose, Sim, SimParams};

/// Most simulation steps one frame takes; time beyond is dropped, so a
/// stall never makes the window catch up for seconds.
pub const MAX_STEPS_PER_FRAME: u64 = 50;
/// Longest wall-clock gap between two frames that still moves the tree, seconds.
const MAX_FRAME_GAP: f64 = 0.25;

/// Animated trees and their clock.
pub struct Motion {
    sims: Vec<(Sim, Vec3)>,
    pose: Pose,
    clock: f64,
}

impl Motion {
    /// The trees at rest (for a mesh only the first tree moves: it is the one skinned).
    pub fn new(trees: &[GrownTree], mesh: bool, params: SimParams) -> Result<Motion, String> {
        let take = if mesh { 1 } else { trees.len() };
        let mut sims = Vec::with_capacity(take);
        for t in trees.iter().take(take) {
            let sim = Sim::new(&t.skeleton, params).map_err(|e| format!("wind: {e}"))?;
            sims.push((sim, t.offset));
        }
        let n = sims.first().map_or(0, |(s, _)| s.len());
        Ok(Motion {
            sims,
            pose: Pose::rest(n),
            clock: 0.0,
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
        self.clock = 0.0;
    }

    /// One step of `dt`.
    pub fn step_once(&mut self) {
        for (s, _) in &mut self.sims {
            s.step();
        }
        self.clock = self.time();
    }

    /// Moves simulated time on by `wall` seconds times `time_scale`, in whole
    /// steps; returns the steps taken.
    pub fn advance(&mut self, wall: f64, time_scale: f64) -> u64 {
        let Some((first, _)) = self.sims.first() else {
            return 0;
        };
        let dt = first.params().dt;
        let wall = if wall.is_finite() {
            wall.clamp(0.0, MAX_FRAME_GAP)
        } else {
            0.0
        };
        self.clock += wall * time_scale.max(0.0);
        let target = (self.clock / dt + 1e-6).floor() as u64;
        let mut n = target.saturating_sub(first.step_count());
        if n > MAX_STEPS_PER_FRAME {
            n = MAX_STEPS_PER_FRAME;
        }
        for (s, _) in &mut self.sims {
            s.steps(n);
        }
        if target > self.steps() {
            self.clock = self.time();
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
        let mut m = Motion::new(&trees, false, SimParams::default()).unwrap();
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
        let mut calm = SimParams::default();
        calm.wind_scale = 0.0;
        m.set_params(calm).unwrap();
        calm.damping = 7.0;
        assert!(m.set_params(calm).unwrap_err().contains("damping"));
    }

    #[test]
    fn a_mesh_moves_its_first_tree_only() {
        let trees = SceneId::A2.spec().grow(0).unwrap();
        let mut m = Motion::new(&trees, true, SimParams::default()).unwrap();
        assert_eq!(m.lines().len(), 1);
        m.advance(0.1, 1.0);
        assert_eq!(m.pose().len(), trees[0].skeleton.len());
    }
}
