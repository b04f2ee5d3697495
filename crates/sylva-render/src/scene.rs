//! A scene's drawables on the GPU: the bridge from `sylva::scene`'s plain
//! data (lines, points, tree mesh and its textures, camera, world) to a [`Frame`].

use crate::renderer::{Frame, GpuLines, GpuPoints, GpuTextures, GpuTree, Renderer};
use crate::RenderError;
use sylva::scene::{LineBatch, SceneContent, SceneSpec};
use sylva::sim::Pose;

/// The uploaded lines, points and skinned tree of one scene.
pub struct SceneGpu {
    /// Unlit lines.
    pub lines: GpuLines,
    /// Unlit points.
    pub points: GpuPoints,
    /// The lit tree, skinned by `joints` nodes.
    pub tree: Option<GpuTree>,
    /// The tree's textures, when the scene has them (uploaded once).
    pub textures: Option<GpuTextures>,
}

impl SceneGpu {
    /// Uploads `content`; its mesh (if any) is skinned by `joints` skeleton
    /// nodes and drawn with the content's textures (if any).
    pub fn new(
        renderer: &Renderer,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        content: &SceneContent,
        joints: usize,
    ) -> Result<SceneGpu, RenderError> {
        let textures = match &content.textures {
            Some(t) => Some(renderer.upload_textures_with_leaf_normals(
                device,
                queue,
                Some(&t.bark),
                Some(&t.leaves),
                content.leaf_normals.as_ref(),
            )?),
            None => None,
        };
        let tree = match (&content.mesh, &textures) {
            (Some(m), Some(t)) => Some(renderer.upload_textured_tree(device, m, joints, t)?),
            (Some(m), None) => Some(renderer.upload_tree(device, m, joints)?),
            (None, _) => None,
        };
        Ok(SceneGpu {
            lines: renderer.upload_lines(device, queue, &content.lines),
            points: renderer.upload_points(device, queue, &content.points),
            tree,
            textures,
        })
    }

    /// Replaces the lines (an animated skeleton).
    pub fn set_lines(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, lines: &[LineBatch]) {
        self.lines.update(device, queue, lines);
    }

    /// Uploads the tree's pose (no-op without a tree).
    pub fn set_pose(&mut self, queue: &wgpu::Queue, pose: &Pose) -> Result<(), RenderError> {
        match &mut self.tree {
            Some(t) => t.set_pose(queue, pose),
            None => Ok(()),
        }
    }

    /// Calls `f` with the frame that shows this scene as `spec` describes it.
    pub fn with_frame<R>(&self, spec: &SceneSpec, f: impl FnOnce(&Frame<'_>) -> R) -> R {
        let trees: Vec<&GpuTree> = self.tree.iter().collect();
        let frame = Frame {
            camera: spec.camera,
            world: &spec.world,
            materials: &spec.materials,
            trees: &trees,
            lines: &[&self.lines],
            points: &[&self.points],
        };
        f(&frame)
    }
}

/// Renders `mesh` (skinned by `joints` nodes, at rest) in the assignment's
/// world, framed by its bounds: a preview picture of any tree (e.g. beside an export).
pub fn preview(
    gpu: &crate::Gpu,
    mesh: &sylva::mesh::TreeMesh,
    joints: usize,
    width: u32,
    height: u32,
) -> Result<image::RgbaImage, RenderError> {
    use sylva::scene::{Camera, Materials, World};
    let (mut lo, mut hi) = mesh.bark.bounds();
    if !mesh.leaves.positions.is_empty() {
        let (l, h) = mesh.leaves.bounds();
        if mesh.bark.positions.is_empty() {
            (lo, hi) = (l, h);
        } else {
            (lo, hi) = (lo.min(l), hi.max(h));
        }
    }
    lo.y = lo.y.max(0.0);
    hi.y = hi.y.max(lo.y);
    let mut off = crate::Offscreen::new(gpu, width, height)?;
    let tree = off.renderer.upload_tree(&gpu.device, mesh, joints)?;
    let world = World::assignment().covering(lo, hi);
    let frame = Frame {
        camera: Camera::framing(lo, hi, width as f32 / height as f32),
        world: &world,
        materials: &Materials::default(),
        trees: &[&tree],
        lines: &[],
        points: &[],
    };
    off.render(gpu, &frame)
}
