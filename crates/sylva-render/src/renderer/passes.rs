//! Recording a frame's passes: the sun's shadow map (only when what it holds
//! changed) and the colour pass (optional depth pre-pass, ground, shaded
//! trees, lines, points), resolved into the output view. Textured leaves
//! are alpha-tested in every pass that writes depth.

use super::drawables::{GpuTree, MeshBuffers};
use super::uniforms::{BARK, GROUND, LEAVES};
use super::{srgb_to_linear, Frame, Renderer, Targets};

/// The parts of `t` drawn opaque into depth: its bark, and its leaves
/// unless they are textured (alpha-tested).
fn opaque(t: &GpuTree) -> impl Iterator<Item = &MeshBuffers> {
    let leaves = t.leaves.as_ref().filter(|l| l.surface.is_none());
    t.bark.as_ref().into_iter().chain(leaves)
}

/// `t`'s textured leaves, which depth passes cut by the atlas's alpha.
fn cutout(t: &GpuTree) -> Option<&MeshBuffers> {
    t.leaves.as_ref().filter(|l| l.surface.is_some())
}

/// What the shadow map holds: the light's matrix and each tree's joints buffer and pose generation.
#[derive(PartialEq)]
pub(super) struct ShadowKey {
    light: [[f32; 4]; 4],
    trees: Vec<(wgpu::Buffer, u64)>,
}

impl ShadowKey {
    /// The key of `trees` drawn from the light `light_view_proj`.
    pub(super) fn new(light_view_proj: [[f32; 4]; 4], trees: &[&GpuTree]) -> ShadowKey {
        ShadowKey {
            light: light_view_proj,
            trees: trees
                .iter()
                .map(|t| (t.joints.clone(), t.generation))
                .collect(),
        }
    }
}

impl Renderer {
    /// Records the shadow pass: the depth of every tree's bark and leaves
    /// from the sun (textured leaves cut by their atlas's alpha).
    pub(super) fn record_shadow_pass(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        trees: &[&GpuTree],
    ) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("sylva shadow pass"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.shadow.view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_bind_group(0, &self.shadow_bind, &[]);
        // Bark and flat leaves are opaque: the plain depth pipeline.
        pass.set_pipeline(&self.pipelines.shadow);
        for t in trees {
            pass.set_bind_group(2, &t.skin, &[]);
            for mb in opaque(t) {
                mb.draw(&mut pass);
            }
        }
        pass.set_pipeline(&self.pipelines.shadow_cutout);
        for t in trees {
            if let Some(mb) = cutout(t) {
                pass.set_bind_group(2, &t.skin, &[]);
                mb.draw_textured(&mut pass);
            }
        }
    }

    /// Records the colour pass of `frame` into `targets`, resolved into `output`
    /// when they are multisampled.
    pub(super) fn record_colour_pass(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        targets: &Targets,
        output: &wgpu::TextureView,
        frame: &Frame<'_>,
    ) {
        let sky = frame.world.sky;
        let clear = if self.format.is_srgb() {
            [sky.r, sky.g, sky.b].map(srgb_to_linear)
        } else {
            [sky.r, sky.g, sky.b]
        };
        let (view, resolve) = match &targets.msaa {
            Some(msaa) => (msaa, Some(output)),
            None => (output, None),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("sylva main pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: resolve,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: clear[0] as f64,
                        g: clear[1] as f64,
                        b: clear[2] as f64,
                        a: if self.output == super::Output::Shaded {
                            1.0
                        } else {
                            0.0
                        },
                    }),
                    store: if resolve.is_some() {
                        wgpu::StoreOp::Discard
                    } else {
                        wgpu::StoreOp::Store
                    },
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        let p = &self.pipelines;
        pass.set_bind_group(0, &self.main_bind, &[]);
        // Optionally the trees' depth first: the shaded pass then shades each
        // pixel once however many leaves overlap.
        if self.depth_prepass {
            pass.set_pipeline(&p.prepass);
            pass.set_bind_group(1, &self.material_binds[BARK], &[]);
            for t in frame.trees {
                pass.set_bind_group(2, &t.skin, &[]);
                for mb in opaque(t) {
                    mb.draw(&mut pass);
                }
            }
            pass.set_pipeline(&p.prepass_cutout);
            for t in frame.trees {
                if let Some(mb) = cutout(t) {
                    pass.set_bind_group(2, &t.skin, &[]);
                    mb.draw_textured(&mut pass);
                }
            }
        }
        if frame.world.ground.is_some() {
            pass.set_pipeline(&p.ground);
            pass.set_bind_group(1, &self.material_binds[GROUND], &[]);
            pass.draw(0..6, 0..1);
        }
        // (part, flat pipeline, textured pipeline)
        let shaded = if self.depth_prepass {
            [
                (BARK, &p.bark, &p.bark_textured),
                (LEAVES, &p.leaves, &p.leaves_textured),
            ]
        } else {
            [
                (BARK, &p.bark_direct, &p.bark_textured_direct),
                (LEAVES, &p.leaves_direct, &p.leaves_textured_direct),
            ]
        };
        for (which, flat, textured) in shaded {
            pass.set_bind_group(1, &self.material_binds[which], &[]);
            for (pipeline, want_textured) in [(flat, false), (textured, true)] {
                let mut set = false;
                for t in frame.trees {
                    let part = if which == BARK { &t.bark } else { &t.leaves };
                    let Some(mb) = part else { continue };
                    if mb.surface.is_some() != want_textured {
                        continue;
                    }
                    if !set {
                        pass.set_pipeline(pipeline);
                        set = true;
                    }
                    pass.set_bind_group(2, &t.skin, &[]);
                    if want_textured {
                        mb.draw_textured(&mut pass);
                    } else {
                        mb.draw(&mut pass);
                    }
                }
            }
        }
        pass.set_pipeline(&p.lines);
        for (b, count) in frame.lines.iter().filter_map(|l| l.vertices.filled()) {
            pass.set_vertex_buffer(0, b.slice(..));
            pass.draw(0..count, 0..1);
        }
        pass.set_pipeline(&p.points);
        for (b, count) in frame.points.iter().filter_map(|p| p.instances.filled()) {
            pass.set_vertex_buffer(0, b.slice(..));
            pass.draw(0..6, 0..count);
        }
    }
}
