//! Frame costs: the GPU frame of C2, D2 and E1 (textured, in the physical
//! wind) at 1920x1080 on whatever adapter
//! wgpu picks (llvmpipe here), and the CPU cost of one animated frame
//! (simulate 1/60 s + write the pose + upload the per-node transforms) for D2
//! and for the mesh issue's large tree (SmallTree, 14 iterations, simplified).

// `criterion_group!` defines a public function it cannot document.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use std::time::Duration;
use sylva::mesh::{Mesh, TreeMesh};
use sylva::scene::{Animated, SceneId, SceneSpec};
use sylva_render::{Gpu, Offscreen, SceneGpu};

fn gpu_frames(c: &mut Criterion) {
    let gpu = Gpu::new().expect("a wgpu adapter");
    eprintln!("adapter: {}", gpu.adapter_description());
    let mut g = c.benchmark_group("gpu_frame_1920x1080");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    for id in [SceneId::C2, SceneId::D2, SceneId::E1] {
        let spec = id.spec();
        let trees = spec.grow(0).unwrap();
        let content = spec.content(&trees, 0).unwrap();
        let mut off = Offscreen::new(&gpu, 1920, 1080).unwrap();
        let n = trees[0].tree.skeleton().len();
        let mut drawn = SceneGpu::new(&off.renderer, &gpu.device, &gpu.queue, &content, n).unwrap();
        let mut anim = Animated::new(&trees[0], &spec.sim).unwrap();
        let mut t = 0.0;
        g.bench_function(id.name(), |b| {
            b.iter(|| {
                if spec.animated {
                    t += 1.0 / 60.0;
                    anim.advance_to(t).unwrap();
                    drawn.set_pose(&gpu.queue, anim.pose()).unwrap();
                }
                drawn.with_frame(&spec, |f| off.draw(&gpu, f)).unwrap();
            })
        });
    }
    g.finish();
}

/// A one-triangle mesh skinned by `joints` nodes: the per-frame upload is the
/// joints buffer alone, whatever the mesh's size.
fn stub_mesh() -> TreeMesh {
    let mut m = Mesh::default();
    for p in [glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Y] {
        m.push_vertex(
            p,
            glam::Vec3::Z,
            glam::Vec2::ZERO,
            glam::Vec4::X.with_w(1.0),
            [0, 0],
            [1.0, 0.0],
        );
    }
    m.indices = vec![0, 1, 2];
    TreeMesh {
        bark: m,
        leaves: Mesh::default(),
    }
}

fn cpu_frame(c: &mut Criterion) {
    let gpu = Gpu::new().expect("a wgpu adapter");
    let off = Offscreen::new(&gpu, 16, 16).unwrap();
    let mut g = c.benchmark_group("cpu_animated_frame");
    let d2 = SceneId::D2.spec();
    let mut large = SceneId::D1.spec();
    large.grow.iterations = Some(14);
    large.title = "large";
    for (name, spec) in [("d2", d2), ("large_14_iterations", large)] {
        let spec: SceneSpec = spec;
        let trees = spec.grow(0).unwrap();
        let n = trees[0].tree.skeleton().len();
        eprintln!("{name}: {n} nodes");
        let mut tree = off
            .renderer
            .upload_tree(&gpu.device, &stub_mesh(), n)
            .unwrap();
        let mut anim = Animated::new(&trees[0], &spec.sim).unwrap();
        let mut t = 0.0;
        g.bench_function(format!("{name}/simulate_and_pose"), |b| {
            b.iter(|| {
                t += 1.0 / 60.0;
                anim.advance_to(t).unwrap();
                criterion::black_box(anim.pose());
            })
        });
        let pose = anim.pose().clone();
        g.bench_function(format!("{name}/upload_and_submit"), |b| {
            b.iter(|| {
                tree.set_pose(&gpu.queue, &pose).unwrap();
                gpu.queue.submit([]);
            })
        });
        g.bench_function(format!("{name}/total"), |b| {
            b.iter(|| {
                t += 1.0 / 60.0;
                anim.advance_to(t).unwrap();
                tree.set_pose(&gpu.queue, anim.pose()).unwrap();
                gpu.queue.submit([]);
            })
        });
    }
    g.finish();
}

criterion_group!(benches, cpu_frame, gpu_frames);
criterion_main!(benches);
