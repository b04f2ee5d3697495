//! GPU skinning against the library's CPU deformation: the same pose drawn
//! both ways gives the same picture.

use image::RgbaImage;
use sylva::scene::{Animated, SceneId, SceneSpec};
use sylva::sim::{deform_tree, Pose, SimParams};
use sylva_render::{Frame, Gpu, Offscreen};

fn draw(
    gpu: &Gpu,
    off: &mut Offscreen,
    spec: &SceneSpec,
    mesh: &sylva::mesh::TreeMesh,
    joints: usize,
    pose: &Pose,
) -> RgbaImage {
    let mut tree = off.renderer.upload_tree(&gpu.device, mesh, joints).unwrap();
    tree.set_pose(&gpu.queue, pose).unwrap();
    let frame = Frame {
        camera: spec.camera,
        world: &spec.world,
        materials: &spec.materials,
        trees: &[&tree],
        lines: &[],
        points: &[],
    };
    off.render(gpu, &frame).unwrap()
}

/// (mean absolute channel difference, fraction of pixels differing by more than 48 in a channel).
fn difference(a: &RgbaImage, b: &RgbaImage) -> (f64, f64) {
    let (mut sum, mut big) = (0u64, 0usize);
    for (p, q) in a.pixels().zip(b.pixels()) {
        let d: Vec<u32> = (0..3)
            .map(|c| (p[c] as i32 - q[c] as i32).unsigned_abs())
            .collect();
        sum += d.iter().map(|&x| x as u64).sum::<u64>();
        big += (d.iter().max().copied().unwrap_or(0) > 48) as usize;
    }
    let n = (a.width() * a.height()) as f64;
    (sum as f64 / (3.0 * n), big as f64 / n)
}

#[test]
fn gpu_skinning_matches_cpu_deformation() {
    let gpu = Gpu::new().expect("a wgpu adapter (install mesa-vulkan-drivers for llvmpipe)");
    // The Hermite model (D2) and the rough model (B2's), both in the wind.
    for id in [SceneId::D2, SceneId::B2] {
        let mut spec = id.spec();
        if id == SceneId::B2 {
            spec.grow.iterations = Some(6);
        }
        let trees = spec.grow(5).unwrap();
        let mesh = spec.content(&trees, 5).unwrap().mesh.unwrap();
        let joints = trees[0].tree.skeleton().len();
        let mut anim = Animated::new(&trees[0], &SimParams::tp3()).unwrap();
        anim.advance_to(2.5).unwrap();
        let pose = anim.pose().clone();
        let rest = Pose::rest(joints);

        let mut off = Offscreen::new(&gpu, 480, 270).unwrap();
        let gpu_skinned = draw(&gpu, &mut off, &spec, &mesh, joints, &pose);
        let cpu_deformed = deform_tree(&mesh, &pose).unwrap();
        let cpu = draw(&gpu, &mut off, &spec, &cpu_deformed, joints, &rest);
        let at_rest = draw(&gpu, &mut off, &spec, &mesh, joints, &rest);
        if let Ok(dir) = std::env::var("SYLVA_TEST_OUT") {
            let n = id.name();
            gpu_skinned.save(format!("{dir}/skin_{n}_gpu.png")).unwrap();
            cpu.save(format!("{dir}/skin_{n}_cpu.png")).unwrap();
            at_rest.save(format!("{dir}/skin_{n}_rest.png")).unwrap();
        }
        let (mean, big) = difference(&gpu_skinned, &cpu);
        let (rest_mean, rest_big) = difference(&gpu_skinned, &at_rest);
        eprintln!(
            "{}: GPU vs CPU: mean {mean:.3}, {big:.5} of pixels differ; posed vs rest: mean {rest_mean:.3}, {rest_big:.5}",
            id.name()
        );
        // Equal here to the last bit on llvmpipe; a GPU that ignored the second
        // joint's weight would differ in about 0.1 % of the pixels (mean 0.14).
        assert!(
            big < 0.0003 && mean < 0.03,
            "GPU skinning differs from CPU deform: {mean} {big}"
        );
        // The comparison can fail: the pose visibly moves the tree.
        assert!(
            rest_big > 5.0 * big.max(1e-4) && rest_big > 0.005,
            "the pose did not move the tree: {rest_big}"
        );
    }
}

#[test]
fn a_pose_of_the_wrong_size_is_refused() {
    let gpu = Gpu::new().expect("a wgpu adapter");
    let off = Offscreen::new(&gpu, 8, 8).unwrap();
    let spec = SceneId::C2.spec();
    let trees = spec.grow(0).unwrap();
    let mesh = spec.content(&trees, 0).unwrap().mesh.unwrap();
    let n = trees[0].tree.skeleton().len();
    let mut tree = off.renderer.upload_tree(&gpu.device, &mesh, n).unwrap();
    assert!(tree.set_pose(&gpu.queue, &Pose::rest(n + 1)).is_err());
    // Joints beyond the skeleton are refused at upload.
    assert!(off.renderer.upload_tree(&gpu.device, &mesh, 3).is_err());
    assert!(off.renderer.upload_tree(&gpu.device, &mesh, 0).is_err());
}

#[test]
fn the_shadow_follows_the_pose() {
    // The shadow map is cached between frames: a new pose must redraw it.
    let gpu = Gpu::new().expect("a wgpu adapter");
    let spec = SceneId::D2.spec();
    let trees = spec.grow(6).unwrap();
    let mesh = spec.content(&trees, 6).unwrap().mesh.unwrap();
    let joints = trees[0].tree.skeleton().len();
    let mut anim = Animated::new(&trees[0], &SimParams::tp3()).unwrap();
    anim.advance_to(3.0).unwrap();
    let pose = anim.pose().clone();
    let mut off = Offscreen::new(&gpu, 320, 180).unwrap();
    let mut tree = off
        .renderer
        .upload_tree(&gpu.device, &mesh, joints)
        .unwrap();
    let mut frame_of = |tree: &sylva_render::GpuTree| {
        let frame = Frame {
            camera: spec.camera,
            world: &spec.world,
            materials: &spec.materials,
            trees: &[tree],
            lines: &[],
            points: &[],
        };
        off.render(&gpu, &frame).unwrap()
    };
    let rest_image = frame_of(&tree);
    let again = frame_of(&tree);
    assert_eq!(rest_image, again, "a cached shadow gives the same frame");
    tree.set_pose(&gpu.queue, &pose).unwrap();
    let posed = frame_of(&tree);
    // Fresh renderer: the reference picture of the posed tree.
    let mut fresh = Offscreen::new(&gpu, 320, 180).unwrap();
    let mut t2 = fresh
        .renderer
        .upload_tree(&gpu.device, &mesh, joints)
        .unwrap();
    t2.set_pose(&gpu.queue, &pose).unwrap();
    let frame = Frame {
        camera: spec.camera,
        world: &spec.world,
        materials: &spec.materials,
        trees: &[&t2],
        lines: &[],
        points: &[],
    };
    let expected = fresh.render(&gpu, &frame).unwrap();
    assert_eq!(
        posed, expected,
        "the shadow map was not redrawn after set_pose"
    );
    assert_ne!(posed, rest_image);
}
