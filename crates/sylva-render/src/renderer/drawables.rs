//! What the renderer draws, on the GPU: skinned tree meshes with their
//! joints buffer (and, when textured, their texture coordinates, tangents
//! and shared textures), line segments and points, and the checks made
//! before upload.

use super::textures::GpuTextures;
use super::uniforms::{Joint, LineVertex, MeshVertex, PointInstance, SurfaceVertex};
use super::{rgba, MAX_JOINTS};
use crate::RenderError;
use sylva::mesh::{Mesh, TreeMesh};
use sylva::scene::{LineBatch, PointBatch};
use sylva::sim::Pose;
use wgpu::util::DeviceExt;

/// One mesh's vertex and index buffers.
pub(super) struct MeshBuffers {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    /// Texture coordinates and tangents (slot 1), with the textures they
    /// index, when the mesh is drawn textured.
    pub(super) surface: Option<(wgpu::Buffer, wgpu::BindGroup)>,
}

impl MeshBuffers {
    /// Uploads `m` (named `what` in errors) skinned by `joint_count` joints,
    /// textured by `textures` when given; `None` when it has no triangles.
    fn upload(
        device: &wgpu::Device,
        m: &Mesh,
        what: &'static str,
        joint_count: usize,
        textures: Option<&wgpu::BindGroup>,
    ) -> Result<Option<MeshBuffers>, RenderError> {
        check_mesh(m, what, joint_count)?;
        if textures.is_some() {
            check_surface(m, what)?;
        }
        if m.indices.is_empty() {
            return Ok(None);
        }
        let limit = device.limits().max_buffer_size;
        let per_vertex = std::mem::size_of::<MeshVertex>()
            + textures.map_or(0, |_| std::mem::size_of::<SurfaceVertex>());
        let bytes = (m.vertex_count() * per_vertex) as u64;
        if bytes > limit || m.indices.len() as u64 * 4 > limit {
            return Err(RenderError::Mesh {
                mesh: what,
                problem: format!(
                    "{} vertices ({bytes} bytes) and {} indices are over this adapter's buffer limit of {limit} bytes",
                    m.vertex_count(),
                    m.indices.len()
                ),
            });
        }
        let verts: Vec<MeshVertex> = (0..m.vertex_count())
            .map(|i| MeshVertex {
                position: m.positions[i].to_array(),
                normal: m.normals[i].to_array(),
                joints: m.joints[i],
                weights: m.weights[i],
            })
            .collect();
        let surface = textures.map(|bind| {
            let records: Vec<SurfaceVertex> = (0..m.vertex_count())
                .map(|i| SurfaceVertex {
                    uv: m.uvs[i].to_array(),
                    tangent: m.tangents.get(i).map_or([0.0; 4], |t| t.to_array()),
                })
                .collect();
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(what),
                contents: bytemuck::cast_slice(&records),
                usage: wgpu::BufferUsages::VERTEX,
            });
            (buffer, bind.clone())
        });
        Ok(Some(MeshBuffers {
            vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(what),
                contents: bytemuck::cast_slice(&verts),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(what),
                contents: bytemuck::cast_slice(&m.indices),
                usage: wgpu::BufferUsages::INDEX,
            }),
            index_count: m.indices.len() as u32,
            surface,
        }))
    }

    /// Binds the buffers to slot 0 and draws every triangle once.
    pub(super) fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.index_count, 0, 0..1);
    }

    /// Binds the surface buffer to slot 1 and the textures to group 3, then
    /// draws (a textured pipeline must be set; no-op without a surface).
    pub(super) fn draw_textured(&self, pass: &mut wgpu::RenderPass<'_>) {
        if let Some((buffer, bind)) = &self.surface {
            pass.set_vertex_buffer(1, buffer.slice(..));
            pass.set_bind_group(3, bind, &[]);
            self.draw(pass);
        }
    }
}

/// A tree mesh on the GPU: bark and leaves uploaded once, skinned by a storage
/// buffer of per-node transforms that [`GpuTree::set_pose`] rewrites.
pub struct GpuTree {
    pub(super) bark: Option<MeshBuffers>,
    pub(super) leaves: Option<MeshBuffers>,
    pub(super) joints: wgpu::Buffer,
    joint_count: usize,
    pub(super) skin: wgpu::BindGroup,
    scratch: Vec<Joint>,
    /// How many poses were written (the shadow map's cache key).
    pub(super) generation: u64,
}

impl GpuTree {
    /// Uploads `mesh` skinned by `joint_count` nodes, at rest, bound through
    /// `skin_layout`; the parts `textures` has textures for are drawn textured.
    pub(super) fn new(
        device: &wgpu::Device,
        skin_layout: &wgpu::BindGroupLayout,
        mesh: &TreeMesh,
        joint_count: usize,
        textures: Option<&GpuTextures>,
    ) -> Result<GpuTree, RenderError> {
        let by_adapter = (device.limits().max_storage_buffer_binding_size as usize)
            / std::mem::size_of::<Joint>();
        if joint_count == 0 || joint_count > MAX_JOINTS.min(by_adapter) {
            return Err(RenderError::JointCount {
                joints: joint_count,
                limit: MAX_JOINTS.min(by_adapter),
            });
        }
        let (bark_tex, leaf_tex) = match textures {
            Some(t) => (t.bark.as_ref(), t.leaves.as_ref()),
            None => (None, None),
        };
        let bark = MeshBuffers::upload(device, &mesh.bark, "bark", joint_count, bark_tex)?;
        let leaves = MeshBuffers::upload(device, &mesh.leaves, "leaves", joint_count, leaf_tex)?;
        let rest = vec![
            Joint {
                rotation: [0.0, 0.0, 0.0, 1.0],
                translation: [0.0; 4],
            };
            joint_count
        ];
        let joints = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sylva joints"),
            contents: bytemuck::cast_slice(&rest),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        });
        let skin = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sylva skin"),
            layout: skin_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: joints.as_entire_binding(),
            }],
        });
        Ok(GpuTree {
            bark,
            leaves,
            joints,
            joint_count,
            skin,
            scratch: Vec::with_capacity(joint_count),
            generation: 0,
        })
    }

    /// Number of joints (skeleton nodes) it is skinned by.
    pub fn joint_count(&self) -> usize {
        self.joint_count
    }
    /// Uploads `pose` (one transform per node): the only per-frame upload of an animated tree.
    pub fn set_pose(&mut self, queue: &wgpu::Queue, pose: &Pose) -> Result<(), RenderError> {
        if pose.len() != self.joint_count || pose.translations.len() != pose.rotations.len() {
            return Err(RenderError::PoseSize {
                pose: pose.len(),
                joints: self.joint_count,
            });
        }
        self.scratch.clear();
        self.scratch.extend(
            pose.rotations
                .iter()
                .zip(&pose.translations)
                .map(|(r, t)| Joint {
                    rotation: r.to_array(),
                    translation: [t.x, t.y, t.z, 0.0],
                }),
        );
        queue.write_buffer(&self.joints, 0, bytemuck::cast_slice(&self.scratch));
        self.generation += 1;
        Ok(())
    }
    /// Whether the bark and the leaves are drawn textured.
    pub fn textured(&self) -> (bool, bool) {
        let t = |m: &Option<MeshBuffers>| m.as_ref().is_some_and(|m| m.surface.is_some());
        (t(&self.bark), t(&self.leaves))
    }
    /// Triangles drawn per frame (bark + leaves).
    pub fn triangle_count(&self) -> u64 {
        [&self.bark, &self.leaves]
            .iter()
            .filter_map(|m| m.as_ref())
            .map(|m| m.index_count as u64 / 3)
            .sum()
    }
}

/// A vertex buffer of `count` records, replaced wholesale and grown when they do not fit.
#[derive(Default)]
pub(super) struct VertexRecords {
    /// The buffer (`None` until the first records arrive).
    pub(super) buffer: Option<wgpu::Buffer>,
    /// How many records it holds.
    pub(super) count: u32,
}

impl VertexRecords {
    /// Replaces the records by `data`, reusing the buffer when they fit.
    fn replace<T: bytemuck::Pod>(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        data: &[T],
    ) {
        self.count = data.len() as u32;
        let bytes: &[u8] = bytemuck::cast_slice(data);
        if bytes.is_empty() {
            return;
        }
        match &self.buffer {
            Some(b) if b.size() >= bytes.len() as u64 => queue.write_buffer(b, 0, bytes),
            _ => {
                self.buffer = Some(
                    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("sylva drawables"),
                        contents: bytes,
                        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                    }),
                )
            }
        }
    }

    /// The buffer and its record count, when it holds any.
    pub(super) fn filled(&self) -> Option<(&wgpu::Buffer, u32)> {
        self.buffer
            .as_ref()
            .filter(|_| self.count > 0)
            .map(|b| (b, self.count))
    }
}

/// Line segments on the GPU.
pub struct GpuLines {
    /// Two vertices per segment.
    pub(super) vertices: VertexRecords,
}

impl GpuLines {
    /// Uploads `batches`.
    pub(super) fn new(device: &wgpu::Device, queue: &wgpu::Queue, batches: &[LineBatch]) -> Self {
        let mut lines = GpuLines {
            vertices: VertexRecords::default(),
        };
        lines.update(device, queue, batches);
        lines
    }

    /// Replaces the segments, reusing the buffer when they fit.
    pub fn update(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, batches: &[LineBatch]) {
        let data: Vec<LineVertex> = batches
            .iter()
            .flat_map(|b| {
                let color = rgba(b.color, 1.0);
                b.segments.iter().flat_map(move |s| {
                    s.iter().map(move |p| LineVertex {
                        position: p.to_array(),
                        color,
                    })
                })
            })
            .collect();
        self.vertices.replace(device, queue, &data);
    }
}

/// Points on the GPU.
pub struct GpuPoints {
    /// One instance per point.
    pub(super) instances: VertexRecords,
}

impl GpuPoints {
    /// Uploads `batches`.
    pub(super) fn new(device: &wgpu::Device, queue: &wgpu::Queue, batches: &[PointBatch]) -> Self {
        let mut points = GpuPoints {
            instances: VertexRecords::default(),
        };
        points.update(device, queue, batches);
        points
    }

    /// Replaces the points, reusing the buffer when they fit.
    pub fn update(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, batches: &[PointBatch]) {
        let data: Vec<PointInstance> = batches
            .iter()
            .flat_map(|b| {
                let color = rgba(b.color, 1.0);
                b.points.iter().map(move |p| PointInstance {
                    position: p.to_array(),
                    size: b.size,
                    color,
                })
            })
            .collect();
        self.instances.replace(device, queue, &data);
    }
}

/// Checks that a mesh drawn textured has a texture coordinate per vertex
/// and a tangent per vertex or none (then its normal map is not applied).
fn check_surface(m: &Mesh, what: &'static str) -> Result<(), RenderError> {
    let n = m.positions.len();
    if m.uvs.len() != n || !(m.tangents.is_empty() || m.tangents.len() == n) {
        return Err(RenderError::Mesh {
            mesh: what,
            problem: format!(
                "{n} positions but {} texture coordinates and {} tangents (a textured mesh needs one each, or no tangents)",
                m.uvs.len(),
                m.tangents.len()
            ),
        });
    }
    if let Some(i) = m.uvs.iter().position(|uv| !uv.is_finite()) {
        return Err(RenderError::Mesh {
            mesh: what,
            problem: format!("vertex {i} has a non-finite texture coordinate"),
        });
    }
    Ok(())
}

/// Checks that `m`'s arrays agree, its indices form triangles of its vertices and its joints are below `joints`.
fn check_mesh(m: &Mesh, what: &'static str, joints: usize) -> Result<(), RenderError> {
    let n = m.positions.len();
    if m.normals.len() != n || m.joints.len() != n || m.weights.len() != n {
        return Err(RenderError::Mesh {
            mesh: what,
            problem: format!(
                "{n} positions but {} normals, {} joints, {} weights",
                m.normals.len(),
                m.joints.len(),
                m.weights.len()
            ),
        });
    }
    if !m.indices.len().is_multiple_of(3) {
        return Err(RenderError::Mesh {
            mesh: what,
            problem: format!("{} indices is not a multiple of 3", m.indices.len()),
        });
    }
    if let Some(i) = m.indices.iter().find(|&&i| i as usize >= n) {
        return Err(RenderError::Mesh {
            mesh: what,
            problem: format!("index {i} is out of range ({n} vertices)"),
        });
    }
    if let Some((v, j)) = m
        .joints
        .iter()
        .enumerate()
        .find(|(_, j)| j[0] as usize >= joints || j[1] as usize >= joints)
    {
        return Err(RenderError::Mesh {
            mesh: what,
            problem: format!("vertex {v} follows joint {j:?}, but there are only {joints} joints"),
        });
    }
    Ok(())
}
