//! The renderer's vocabulary: camera, lights, the world around the tree and
//! the materials of its meshes. Colours are [`Color`]s (display-encoded sRGB,
//! see [`crate::color`]).

pub use crate::color::Color;
use glam::{Mat4, Vec3};

/// A camera with three.js's conventions: vertical field of view in
/// degrees, looking from `eye` at `target` with `up`; perspective unless
/// `ortho` gives an orthographic view's half extents.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Where the camera is.
    pub eye: Vec3,
    /// The point it looks at.
    pub target: Vec3,
    /// Up direction.
    pub up: Vec3,
    /// Vertical field of view, degrees.
    pub fov_y_degrees: f32,
    /// Near plane distance.
    pub near: f32,
    /// Far plane distance.
    pub far: f32,
    /// Half width and half height of an orthographic view, world units
    /// (`None`: perspective at `fov_y_degrees`; an impostor's views).
    pub ortho: Option<glam::Vec2>,
}

impl Camera {
    /// The assignment's camera (fov 75, near 0.1, far 1000) at `eye` looking at `target`.
    pub fn looking(eye: Vec3, target: Vec3) -> Camera {
        Camera {
            eye,
            target,
            up: Vec3::Y,
            fov_y_degrees: 75.0,
            near: 0.1,
            far: 1000.0,
            ortho: None,
        }
    }
    /// The assignment's camera looking along -Z at the box `lo..hi` (along
    /// -X when the box is a flat one seen edge-on from +Z, see
    /// [`face_on_azimuth`]), far enough that the box's bounding sphere fits
    /// the view at `aspect`; its far plane moves out past the sphere when
    /// the box is too big for the assignment's 1000 (ABOP trees are
    /// hundreds of units tall).
    pub fn framing(lo: Vec3, hi: Vec3, aspect: f32) -> Camera {
        let centre = (lo + hi) * 0.5;
        let r = ((hi - lo).length() * 0.5).max(1e-3);
        let half_v = 37.5f32.to_radians();
        let half_h = (half_v.tan() * aspect.max(1e-3)).atan();
        let d = r / half_v.min(half_h).sin();
        let (sa, ca) = face_on_azimuth(lo, hi, 0.0).sin_cos();
        let mut c = Camera::looking(centre + Vec3::new(sa, 0.0, ca) * d, centre);
        c.far = c.far.max(2.0 * (d + r));
        c
    }
    /// World to view transform.
    pub fn view(&self) -> Mat4 {
        Mat4::look_at_rh(self.eye, self.target, self.up)
    }
    /// View to clip transform for `aspect` = width / height, depth 0..1 (wgpu, Vulkan, D3D).
    /// An orthographic view ignores `aspect`: its extents are its own.
    pub fn projection(&self, aspect: f32) -> Mat4 {
        if let Some(h) = self.ortho {
            return Mat4::orthographic_rh(-h.x, h.x, -h.y, h.y, self.near, self.far);
        }
        Mat4::perspective_rh(self.fov_y_degrees.to_radians(), aspect, self.near, self.far)
    }
    /// World to clip transform.
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        self.projection(aspect) * self.view()
    }
}

/// The azimuth (about +Y; 0: the eye on +Z, as [`Camera::framing`] puts
/// it) from which to look at the box `lo..hi`: `azimuth` itself, or a
/// quarter turn from it when the box is flat and seen edge-on from there
/// (its extent across the view under a quarter of its extent along it). A
/// grammar drawn in one plane by the assignment's turtle, whose `+` and
/// `-` turn about X, grows in the YZ plane, which the default view along
/// -Z sees as a stick.
pub fn face_on_azimuth(lo: Vec3, hi: Vec3, azimuth: f32) -> f32 {
    let e = (hi - lo).abs();
    let (sa, ca) = azimuth.sin_cos();
    let along = e.x * sa.abs() + e.z * ca.abs();
    let across = e.x * ca.abs() + e.z * sa.abs();
    if across.is_finite() && along > 0.0 && across < 0.25 * along {
        azimuth + std::f32::consts::FRAC_PI_2
    } else {
        azimuth
    }
}

/// The sun: a directional light shining from `position` towards `target`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Where the light sits (with `target`, gives its direction and its shadow camera).
    pub position: Vec3,
    /// Where it points.
    pub target: Vec3,
    /// Colour.
    pub color: Color,
    /// Intensity.
    pub intensity: f32,
    /// Its shadow map, if it casts shadows.
    pub shadow: Option<ShadowMap>,
}

/// A directional light's shadow: an orthographic camera at the light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowMap {
    /// The camera spans -half_extent..half_extent on both axes.
    pub half_extent: f32,
    /// Near plane distance from the light.
    pub near: f32,
    /// Far plane distance from the light.
    pub far: f32,
    /// Width and height of the map, texels.
    pub size: u32,
}

/// A hemisphere light: `sky` from above, `ground` from below, blended by the normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HemisphereLight {
    /// Colour from straight up.
    pub sky: Color,
    /// Colour from straight down.
    pub ground: Color,
    /// Intensity.
    pub intensity: f32,
}

/// The ground: a square at y = 0 that receives shadows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ground {
    /// Its Lambert colour.
    pub color: Color,
    /// Side length.
    pub size: f32,
}

/// Everything around the tree: sky, ground and lights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct World {
    /// Clear colour.
    pub sky: Color,
    /// The ground plane, if any.
    pub ground: Option<Ground>,
    /// Ambient light colour (intensity 1).
    pub ambient: Color,
    /// Hemisphere light, if any.
    pub hemisphere: Option<HemisphereLight>,
    /// Directional light, if any.
    pub sun: Option<DirectionalLight>,
}

impl World {
    /// A black void with no light: the debug scenes (lines and points are unlit).
    pub fn void() -> World {
        World {
            sky: Color::BLACK,
            ground: None,
            ambient: Color::BLACK,
            hemisphere: None,
            sun: None,
        }
    }
    /// This world with its sun and shadow camera widened to cover the box
    /// `lo..hi` (trees larger than the assignment's): the sun stays at least
    /// 5 above the top, the shadow camera spans at least the box's reach.
    pub fn covering(mut self, lo: Vec3, hi: Vec3) -> World {
        if let Some(sun) = &mut self.sun {
            let reach = lo.abs().max(hi.abs());
            sun.position.y = sun.position.y.max(hi.y + 5.0);
            if let Some(sh) = &mut sun.shadow {
                sh.half_extent = sh.half_extent.max(reach.x.max(reach.z) * 1.1);
            }
        }
        self
    }
    /// The assignment's "world": sky 0x87CEEB, ground 2000 x 2000 Lambert 0x567D46,
    /// directional light 1 from (0,10,0) with a 2048^2 shadow map over -5..5,
    /// ambient 0x404040, hemisphere 0xFFFFBB / 0x080820 at 0.5.
    pub fn assignment() -> World {
        World {
            sky: Color::hex(0x87ceeb),
            ground: Some(Ground {
                color: Color::hex(0x567d46),
                size: 2000.0,
            }),
            ambient: Color::hex(0x404040),
            hemisphere: Some(HemisphereLight {
                sky: Color::hex(0xffffbb),
                ground: Color::hex(0x080820),
                intensity: 0.5,
            }),
            sun: Some(DirectionalLight {
                position: Vec3::new(0.0, 10.0, 0.0),
                target: Vec3::ZERO,
                color: Color::WHITE,
                intensity: 1.0,
                shadow: Some(ShadowMap {
                    half_extent: 5.0,
                    near: 0.5,
                    far: 1000.0,
                    size: 2048,
                }),
            }),
        }
    }
}

/// Surface materials of a tree mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Materials {
    /// Bark: Lambert (diffuse only), single-sided.
    pub bark: Color,
    /// Leaves: Phong, double-sided.
    pub leaves: Color,
    /// Leaves' specular colour (three.js's Phong default 0x111111).
    pub leaves_specular: Color,
    /// Leaves' shininess (three.js's Phong default 30).
    pub leaves_shininess: f32,
    /// Whether the bark receives shadows (the references: yes, it is dark under the canopy).
    pub bark_receives_shadows: bool,
    /// Whether the leaves receive shadows (the references: no, their lit share matches unshadowed leaves).
    pub leaves_receive_shadows: bool,
}

impl Default for Materials {
    fn default() -> Self {
        Materials {
            bark: crate::color::BARK,
            leaves: crate::color::LEAVES,
            leaves_specular: Color::hex(0x111111),
            leaves_shininess: 30.0,
            bark_receives_shadows: true,
            leaves_receive_shadows: false,
        }
    }
}
