//! A scene's drawables on the GPU: the bridge from `sylva::scene`'s plain
//! data (lines, points, tree mesh, camera, world) to a [`Frame`].

use crate::renderer::{Frame, GpuLines, GpuPoints, GpuTree, Renderer};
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
}

impl SceneGpu {
    /// Uploads `content`; its mesh (if any) is skinned by `joints` skeleton nodes.
    pub fn new(
        renderer: &Renderer,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        content: &SceneContent,
        joints: usize,
    ) -> Result<SceneGpu, RenderError> {
        let tree = match &content.mesh {
            Some(m) => Some(renderer.upload_tree(device, m, joints)?),
            None => None,
        };
        Ok(SceneGpu {
            lines: renderer.upload_lines(device, queue, &content.lines),
            points: renderer.upload_points(device, queue, &content.points),
            tree,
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
