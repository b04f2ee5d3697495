//! The viewer's orbit camera, after three.js's `OrbitControls`: a target, a
//! distance and two angles (azimuth about +Y, polar angle from +Y). Mouse
//! input is turned into rotate, pan and zoom here; the result is a
//! `sylva::scene::Camera` for the renderer. Pure data, unit-tested.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::f32::consts::PI;
use sylva::scene::Camera;

/// The vertical field of view of every camera, degrees (the assignment's).
pub const FOV_Y_DEGREES: f32 = 75.0;
/// Closest the camera gets to its target.
pub const MIN_DISTANCE: f32 = 0.02;
/// Farthest the camera gets from its target.
pub const MAX_DISTANCE: f32 = 900.0;
/// Smallest polar angle (just short of looking straight down).
const MIN_POLAR: f32 = 1e-3;

/// How high above the ground the eye stays in the world scenes, at a
/// distance `d` from its target: level with the ground, the ground plane is
/// seen edge-on and vanishes.
pub fn ground_clearance(d: f32) -> f32 {
    (0.02 * d).max(0.05)
}

/// An orbiting camera: where it looks, from how far and from which direction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Orbit {
    /// The point orbited and looked at.
    pub target: [f32; 3],
    /// Distance from the target.
    pub distance: f32,
    /// Angle about +Y, radians (0: the camera is on +Z).
    pub azimuth: f32,
    /// Angle from +Y, radians (pi/2: level with the target).
    pub polar: f32,
    /// Keep the camera above the ground (polar <= 90 deg, target.y >= 0,
    /// the eye at least [`ground_clearance`] up), as in the world scenes.
    pub above_ground: bool,
}

impl Default for Orbit {
    fn default() -> Self {
        Orbit::looking(Vec3::new(0.0, 2.0, 8.0), Vec3::new(0.0, 2.0, 0.0), true)
    }
}

impl Orbit {
    /// The orbit that puts the camera at `eye` looking at `target`.
    pub fn looking(eye: Vec3, target: Vec3, above_ground: bool) -> Orbit {
        let d = eye - target;
        let distance = d.length().clamp(MIN_DISTANCE, MAX_DISTANCE);
        let (azimuth, polar) = if d.length() > 1e-9 {
            let n = d / d.length();
            (n.x.atan2(n.z), n.y.clamp(-1.0, 1.0).acos())
        } else {
            (0.0, PI / 2.0)
        };
        let mut o = Orbit {
            target: target.to_array(),
            distance,
            azimuth,
            polar,
            above_ground,
        };
        o.clamp();
        o
    }

    /// The orbit of a scene's camera (its eye and target).
    pub fn of_camera(c: &Camera, above_ground: bool) -> Orbit {
        Orbit::looking(c.eye, c.target, above_ground)
    }

    /// The target as a vector.
    pub fn target(&self) -> Vec3 {
        Vec3::from(self.target)
    }

    /// Unit vector from the target to the camera.
    pub fn direction(&self) -> Vec3 {
        let (sp, cp) = self.polar.sin_cos();
        let (sa, ca) = self.azimuth.sin_cos();
        Vec3::new(sp * sa, cp, sp * ca)
    }

    /// Where the camera is.
    pub fn eye(&self) -> Vec3 {
        self.target() + self.direction() * self.distance
    }

    /// The renderer's camera (fov 75, near 0.1 scaled down for close-ups, far 1000).
    pub fn camera(&self) -> Camera {
        let mut c = Camera::looking(self.eye(), self.target());
        c.fov_y_degrees = FOV_Y_DEGREES;
        c.near = (self.distance * 0.01).clamp(0.001, 0.1);
        c
    }

    /// Keeps every value in range (and finite: bad settings files cannot break it).
    pub fn clamp(&mut self) {
        if !self.target.iter().all(|v| v.is_finite()) {
            self.target = [0.0, 0.0, 0.0];
        }
        if !self.distance.is_finite() {
            self.distance = 8.0;
        }
        if !self.azimuth.is_finite() {
            self.azimuth = 0.0;
        }
        if !self.polar.is_finite() {
            self.polar = PI / 2.0;
        }
        self.distance = self.distance.clamp(MIN_DISTANCE, MAX_DISTANCE);
        self.azimuth = self.azimuth.rem_euclid(2.0 * PI);
        let max_polar = if self.above_ground {
            PI / 2.0
        } else {
            PI - MIN_POLAR
        };
        self.polar = self.polar.clamp(MIN_POLAR, max_polar);
        if self.above_ground {
            let lift = ground_clearance(self.distance) - self.polar.cos() * self.distance;
            self.target[1] = self.target[1].max(0.0).max(lift);
        }
    }

    /// Left-drag: `dx`, `dy` pixels of a view `height` pixels tall turn the
    /// camera as OrbitControls does (a full view height is a full turn).
    pub fn rotate(&mut self, dx: f32, dy: f32, height: f32) {
        let h = height.max(1.0);
        self.azimuth -= 2.0 * PI * dx / h;
        self.polar -= 2.0 * PI * dy / h;
        self.clamp();
    }

    /// Right- or shift-drag: moves the target in the view plane so the point
    /// under the cursor follows it (at the target's depth).
    pub fn pan(&mut self, dx: f32, dy: f32, height: f32) {
        let h = height.max(1.0);
        let scale = 2.0 * self.distance * (FOV_Y_DEGREES.to_radians() * 0.5).tan() / h;
        let forward = -self.direction();
        let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
        let up = right.cross(forward).normalize_or(Vec3::Y);
        let t = self.target() - right * dx * scale + up * dy * scale;
        self.target = t.to_array();
        self.clamp();
    }

    /// Wheel: `steps` notches (positive: towards the target), 5% each.
    pub fn zoom(&mut self, steps: f32) {
        self.distance *= 0.95f32.powf(steps.clamp(-500.0, 500.0));
        self.clamp();
    }

    /// Moves back so a view of `aspect` (width / height) narrower than the
    /// reference pictures' 16:9 still shows their full width (A2's row of
    /// trees); wider views keep the distance.
    pub fn fit_reference_width(&mut self, aspect: f32) {
        const REFERENCE: f32 = 16.0 / 9.0;
        if !(aspect.is_finite() && aspect > 0.0 && aspect < REFERENCE) {
            return;
        }
        // At a fixed vertical fov the visible width is proportional to distance x aspect.
        self.distance *= REFERENCE / aspect;
        self.clamp();
    }

    /// Looks at the box `lo..hi` from the current direction (a quarter turn
    /// from it when that sees a flat box edge-on:
    /// [`sylva::scene::face_on_azimuth`]), close enough that its bounding
    /// sphere just fits a view of `aspect` = width / height.
    pub fn frame(&mut self, lo: Vec3, hi: Vec3, aspect: f32) {
        if !(lo.is_finite() && hi.is_finite()) {
            return;
        }
        let centre = (lo + hi) * 0.5;
        let r = ((hi - lo).length() * 0.5).max(0.05);
        let half_v = (FOV_Y_DEGREES * 0.5).to_radians();
        let half_h = (half_v.tan() * aspect.max(0.1)).atan();
        self.target = centre.to_array();
        // A flat tree seen edge-on from here is turned to face the camera.
        self.azimuth = sylva::scene::face_on_azimuth(lo, hi, self.azimuth);
        self.distance = r / half_v.min(half_h).sin() * 1.05;
        self.clamp();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-4
    }

    #[test]
    fn looking_round_trips_eye_and_target() {
        let eye = Vec3::new(1.0, 3.0, 6.0);
        let target = Vec3::new(0.5, 3.0, 0.0);
        let o = Orbit::looking(eye, target, false);
        assert!(close(o.eye(), eye), "{:?}", o.eye());
        assert!(close(o.target(), target));
        let c = o.camera();
        assert!(close(c.eye, eye) && close(c.target, target));
    }

    #[test]
    fn rotate_keeps_distance_and_turns_like_orbit_controls() {
        let mut o = Orbit::looking(Vec3::new(0.0, 2.0, 8.0), Vec3::new(0.0, 2.0, 0.0), false);
        let before = o.eye();
        // Dragging right by a quarter of the height turns the camera a quarter turn left (to -X).
        o.rotate(100.0, 0.0, 400.0);
        assert!((o.eye() - o.target()).length() - 8.0 < 1e-4);
        assert!(o.eye().x < -7.9, "{:?}", o.eye());
        assert!(!close(o.eye(), before));
        // Dragging down moves the camera up.
        let y = o.eye().y;
        o.rotate(0.0, 20.0, 400.0);
        assert!(o.eye().y > y);
    }

    #[test]
    fn stays_above_the_ground_in_world_scenes() {
        let mut o = Orbit::looking(Vec3::new(0.0, 2.0, 8.0), Vec3::new(0.0, 2.0, 0.0), true);
        o.rotate(0.0, -10_000.0, 400.0); // drag far up: would go under
        assert!(o.polar <= PI / 2.0 + 1e-6);
        assert!(o.eye().y >= o.target().y - 1e-4);
        o.pan(0.0, 100_000.0, 400.0); // pan the target far down
        assert!(o.target().y >= 0.0 && o.eye().y >= 0.0);
        // Level with the target and panned down (a right-drag upwards), the
        // eye stays above the ground, so the ground is not seen edge-on.
        let mut level = Orbit::looking(Vec3::new(0.0, 2.0, 8.0), Vec3::new(0.0, 2.0, 0.0), true);
        level.pan(0.0, -300.0, 400.0);
        assert!(
            level.eye().y >= ground_clearance(level.distance) - 1e-5,
            "{:?}",
            level.eye()
        );
        // Without the ground, the camera may go below.
        let mut free = Orbit::looking(Vec3::new(0.0, 3.0, 6.0), Vec3::new(0.0, 3.0, 0.0), false);
        free.rotate(0.0, -100.0, 400.0);
        assert!(free.eye().y < 3.0);
    }

    #[test]
    fn pan_moves_target_and_eye_together() {
        let mut o = Orbit::looking(Vec3::new(0.0, 2.0, 8.0), Vec3::new(0.0, 2.0, 0.0), false);
        let (e0, t0) = (o.eye(), o.target());
        o.pan(50.0, 0.0, 500.0);
        let (e1, t1) = (o.eye(), o.target());
        assert!(close(e1 - e0, t1 - t0));
        assert!(t1.x < t0.x, "dragging right moves the target left: {t1:?}");
        o.pan(0.0, 50.0, 500.0);
        assert!(o.target().y > t1.y, "dragging down moves the target up");
    }

    #[test]
    fn zoom_and_frame() {
        let mut o = Orbit::default();
        let d = o.distance;
        o.zoom(1.0);
        assert!((o.distance - d * 0.95).abs() < 1e-5);
        o.zoom(-1e6);
        assert_eq!(o.distance, MAX_DISTANCE);
        o.frame(
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(1.0, 4.0, 1.0),
            16.0 / 9.0,
        );
        assert!(close(o.target(), Vec3::new(0.0, 2.0, 0.0)));
        // The bounding sphere (radius sqrt(6)) fits the vertical half-angle.
        let r = 6f32.sqrt();
        assert!(o.distance * (FOV_Y_DEGREES * 0.5).to_radians().sin() >= r);
        assert!(o.distance < 2.0 * r / (FOV_Y_DEGREES * 0.5).to_radians().sin());
    }

    #[test]
    fn narrow_views_step_back_to_the_reference_width() {
        let mut o = Orbit::looking(Vec3::new(0.0, 3.0, 20.0), Vec3::new(0.0, 3.0, 0.0), false);
        let half_width =
            |o: &Orbit, aspect: f32| o.distance * (FOV_Y_DEGREES * 0.5).to_radians().tan() * aspect;
        let want = half_width(&o, 16.0 / 9.0);
        o.fit_reference_width(1.25);
        assert!((half_width(&o, 1.25) - want).abs() < 1e-3);
        let d = o.distance;
        o.fit_reference_width(2.5);
        assert_eq!(o.distance, d, "wide views keep the distance");
    }

    #[test]
    fn clamp_repairs_non_finite_values() {
        let mut o = Orbit {
            target: [f32::NAN, 0.0, 0.0],
            distance: f32::INFINITY,
            azimuth: f32::NAN,
            polar: -5.0,
            above_ground: true,
        };
        o.clamp();
        assert!(o.eye().is_finite());
    }
}
