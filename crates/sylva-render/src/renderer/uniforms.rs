//! The data the shaders read, laid out as WGSL expects: the per-frame
//! globals, the three material slots, the vertex and instance records and
//! the per-node skinning transforms, with the vertex layouts that describe them.

use super::{rgba, scaled};
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};
use sylva::scene::{Camera, Color, Materials, World};

/// The material slot of the bark.
pub(super) const BARK: usize = 0;
/// The material slot of the leaves.
pub(super) const LEAVES: usize = 1;
/// The material slot of the ground.
pub(super) const GROUND: usize = 2;

/// Camera, viewport, lights and shadow parameters of one frame (group 0, binding 0).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct Globals {
    view_proj: [[f32; 4]; 4],
    /// The sun's view-projection into the shadow map (identity without shadows).
    pub(super) light_view_proj: [[f32; 4]; 4],
    camera_pos: [f32; 4],
    viewport: [f32; 4],
    sun_dir: [f32; 4],
    sun_color: [f32; 4],
    ambient: [f32; 4],
    hemi_sky: [f32; 4],
    hemi_ground: [f32; 4],
    params: [f32; 4],
}

impl Globals {
    /// The uniforms for `camera` and `world` on a `width` x `height` target;
    /// `decode` converts shaded colours to linear (sRGB targets), `shadow_size`
    /// is the shadow map's side in texels, `output` what the colour pass writes.
    pub(super) fn new(
        camera: &Camera,
        world: &World,
        (width, height): (u32, u32),
        decode: bool,
        shadow_size: u32,
        output: super::Output,
    ) -> Globals {
        let aspect = width as f32 / height.max(1) as f32;
        let view_proj = camera.view_projection(aspect);
        let (sun_dir, sun_color, light_view_proj) = match world.sun {
            Some(s) => {
                let d = (s.position - s.target).normalize_or(Vec3::Y);
                let lvp = match s.shadow {
                    Some(sh) => {
                        let up = if d.cross(Vec3::Y).length() < 1e-4 {
                            Vec3::NEG_Z
                        } else {
                            Vec3::Y
                        };
                        let e = sh.half_extent;
                        Mat4::orthographic_rh(-e, e, -e, e, sh.near, sh.far)
                            * Mat4::look_at_rh(s.position, s.target, up)
                    }
                    None => Mat4::IDENTITY,
                };
                let mut color = scaled(s.color, s.intensity);
                color[3] = if s.shadow.is_some() { 1.0 } else { 0.0 };
                ([d.x, d.y, d.z, 1.0], color, lvp)
            }
            None => ([0.0, 1.0, 0.0, 0.0], [0.0; 4], Mat4::IDENTITY),
        };
        let (hemi_sky, hemi_ground) = match world.hemisphere {
            Some(h) => (scaled(h.sky, h.intensity), scaled(h.ground, h.intensity)),
            None => ([0.0; 4], [0.0; 4]),
        };
        let shadow = world.sun.and_then(|s| s.shadow);
        let bias = shadow.map_or(0.0, |s| 0.01 / (s.far - s.near).max(1e-3));
        Globals {
            view_proj: view_proj.to_cols_array_2d(),
            light_view_proj: light_view_proj.to_cols_array_2d(),
            camera_pos: camera.eye.extend(1.0).to_array(),
            viewport: [
                width as f32,
                height as f32,
                1.0 / width.max(1) as f32,
                1.0 / height.max(1) as f32,
            ],
            sun_dir,
            sun_color,
            ambient: scaled(world.ambient, 1.0),
            hemi_sky,
            hemi_ground,
            params: [
                if decode { 1.0 } else { 0.0 },
                bias,
                1.0 / shadow_size as f32,
                match output {
                    super::Output::Shaded => 0.0,
                    super::Output::Albedo => 1.0,
                    super::Output::Normals => 2.0,
                },
            ],
        }
    }
}

/// One material's colour, specular and flags (group 1, binding 0).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct MaterialUniform {
    color: [f32; 4],
    specular: [f32; 4],
    flags: [f32; 4],
}

impl MaterialUniform {
    /// The bark, leaves and ground materials, in the order of [`BARK`], [`LEAVES`], [`GROUND`].
    pub(super) fn slots(m: &Materials, world: &World) -> [MaterialUniform; 3] {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        [
            MaterialUniform {
                color: rgba(m.bark, 1.0),
                specular: [0.0; 4],
                flags: [0.0, 0.0, 0.0, flag(m.bark_receives_shadows)],
            },
            MaterialUniform {
                color: rgba(m.leaves, 1.0),
                specular: rgba(m.leaves_specular, m.leaves_shininess),
                flags: [1.0, 1.0, 0.0, flag(m.leaves_receive_shadows)],
            },
            MaterialUniform {
                color: rgba(world.ground.map_or(Color::BLACK, |g| g.color), 1.0),
                specular: [0.0; 4],
                flags: [0.0, 0.0, world.ground.map_or(0.0, |g| g.size * 0.5), 1.0],
            },
        ]
    }
}

/// One skinning vertex as the shaders read it.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct MeshVertex {
    pub(super) position: [f32; 3],
    pub(super) normal: [f32; 3],
    pub(super) joints: [u32; 2],
    pub(super) weights: [f32; 2],
}

impl MeshVertex {
    /// The vertex buffer layout of mesh vertices.
    pub(super) const LAYOUT: wgpu::VertexBufferLayout<'static> = buffer_layout::<MeshVertex>(
        wgpu::VertexStepMode::Vertex,
        &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32x2, 3 => Float32x2],
    );
}

/// A vertex's texture coordinate and tangent, the second vertex buffer of
/// textured meshes (tangent w = 0: the mesh has none, the normal map is not applied).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct SurfaceVertex {
    pub(super) uv: [f32; 2],
    pub(super) tangent: [f32; 4],
}

impl SurfaceVertex {
    /// The vertex buffer layout of surface attributes (slot 1, after [`MeshVertex`]'s).
    pub(super) const LAYOUT: wgpu::VertexBufferLayout<'static> = buffer_layout::<SurfaceVertex>(
        wgpu::VertexStepMode::Vertex,
        &wgpu::vertex_attr_array![4 => Float32x2, 5 => Float32x4],
    );
}

/// A node's transform from rest, as the shaders read it.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable, Debug, PartialEq)]
pub struct Joint {
    /// Unit quaternion (x, y, z, w).
    pub rotation: [f32; 4],
    /// Translation (w unused).
    pub translation: [f32; 4],
}

/// One end of a line segment.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct LineVertex {
    pub(super) position: [f32; 3],
    pub(super) color: [f32; 4],
}

impl LineVertex {
    /// The vertex buffer layout of line vertices.
    pub(super) const LAYOUT: wgpu::VertexBufferLayout<'static> = buffer_layout::<LineVertex>(
        wgpu::VertexStepMode::Vertex,
        &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4],
    );
}

/// One point, drawn as an instanced screen-space quad.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct PointInstance {
    pub(super) position: [f32; 3],
    pub(super) size: f32,
    pub(super) color: [f32; 4],
}

impl PointInstance {
    /// The per-instance buffer layout of points.
    pub(super) const LAYOUT: wgpu::VertexBufferLayout<'static> = buffer_layout::<PointInstance>(
        wgpu::VertexStepMode::Instance,
        &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Float32x4],
    );
}

/// A buffer layout of records of type `T`, one per vertex or per instance.
const fn buffer_layout<T>(
    step_mode: wgpu::VertexStepMode,
    attributes: &'static [wgpu::VertexAttribute],
) -> wgpu::VertexBufferLayout<'static> {
    wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<T>() as u64,
        step_mode,
        attributes,
    }
}
