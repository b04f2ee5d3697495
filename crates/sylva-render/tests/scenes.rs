//! Every scene rendered small on a real adapter (llvmpipe in CI), each image
//! checked for the content it must have: not blank, tree pixels where the
//! tree projects, nothing far from it, sky and ground and shadow where they are.

use image::RgbaImage;
use sylva::scene::{Animated, Color, LineBatch, SceneId, SceneSpec};
use sylva::sim::SimParams;
use sylva_render::{Gpu, Offscreen, SceneGpu};

const W: u32 = 320;
const H: u32 = 180;

struct Rendered {
    img: RgbaImage,
    /// Projected bounding box of the scene's skeletons (pixels: x0, y0, x1, y1).
    bbox: (f32, f32, f32, f32),
    /// Where the first tree's root projects (pixels).
    root: (f32, f32),
}

fn render(gpu: &Gpu, id: SceneId, time: Option<f64>) -> Rendered {
    let spec: SceneSpec = id.spec();
    let trees = spec.grow(1).unwrap();
    let content = spec.content(&trees, 1).unwrap();
    let mut off = Offscreen::new(gpu, W, H).unwrap();
    let joints = trees[0].tree.skeleton().len();
    let mut drawn =
        SceneGpu::new(&off.renderer, &gpu.device, &gpu.queue, &content, joints).unwrap();
    if let Some(t) = time {
        let mut a = Animated::new(&trees[0], &SimParams::tp3()).unwrap();
        a.advance_to(t).unwrap();
        if spec.has_mesh() {
            drawn.set_pose(&gpu.queue, a.pose()).unwrap();
        } else {
            let lines = [LineBatch {
                segments: a.segments(),
                color: Color::WHITE,
            }];
            drawn.set_lines(&gpu.device, &gpu.queue, &lines);
        }
    }
    let img = drawn.with_frame(&spec, |f| off.render(gpu, f)).unwrap();
    let m = spec.camera.view_projection(W as f32 / H as f32);
    let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
    for t in &trees {
        for n in &t.tree.skeleton().nodes {
            for p in [n.p0, n.p1] {
                let q = m.project_point3(p + t.offset);
                let (x, y) = ((q.x * 0.5 + 0.5) * W as f32, (0.5 - q.y * 0.5) * H as f32);
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            }
        }
    }
    if let Ok(dir) = std::env::var("SYLVA_TEST_OUT") {
        img.save(format!("{dir}/small_{}.png", id.name())).unwrap();
    }
    let q = m.project_point3(trees[0].tree.skeleton().nodes[0].p0 + trees[0].offset);
    Rendered {
        img,
        bbox: (x0, y0, x1, y1),
        root: ((q.x * 0.5 + 0.5) * W as f32, (0.5 - q.y * 0.5) * H as f32),
    }
}

fn near(p: &image::Rgba<u8>, c: [u8; 3], tol: i32) -> bool {
    (0..3).all(|i| (p[i] as i32 - c[i] as i32).abs() <= tol)
}

fn count(
    img: &RgbaImage,
    region: (u32, u32, u32, u32),
    pred: impl Fn(&image::Rgba<u8>) -> bool,
) -> usize {
    let (x0, y0, x1, y1) = region;
    (y0..y1.min(img.height()))
        .flat_map(|y| (x0..x1.min(img.width())).map(move |x| (x, y)))
        .filter(|&(x, y)| pred(img.get_pixel(x, y)))
        .count()
}

fn inflate(b: (f32, f32, f32, f32), m: f32) -> (u32, u32, u32, u32) {
    let c = |v: f32| v.max(0.0) as u32;
    (c(b.0 - m), c(b.1 - m), c(b.2 + m + 1.0), c(b.3 + m + 1.0))
}

/// A debug scene: black background, lit pixels inside the tree's box and
/// (almost) none outside it, and the colours it must show.
fn check_lines(r: &Rendered, name: &str, colours: &[[u8; 3]]) {
    let lit = |p: &image::Rgba<u8>| p[0].max(p[1]).max(p[2]) > 40;
    let all = count(&r.img, (0, 0, W, H), lit);
    let inside = count(&r.img, inflate(r.bbox, 3.0), lit);
    assert!(all > 200, "{name}: only {all} lit pixels");
    assert!(
        inside as f64 >= 0.99 * all as f64,
        "{name}: {} of {all} lit pixels lie outside the tree",
        all - inside
    );
    let box_area = ((r.bbox.2 - r.bbox.0) * (r.bbox.3 - r.bbox.1)).max(1.0);
    assert!(
        (all as f32) < 0.9 * box_area,
        "{name}: the tree's box is filled"
    );
    assert!(
        near(r.img.get_pixel(2, 2), [0, 0, 0], 0),
        "{name}: corner not black"
    );
    for &c in colours {
        let n = count(&r.img, (0, 0, W, H), |p| near(p, c, 60));
        assert!(n > 10, "{name}: no pixel near colour {c:?}");
    }
}

/// A world scene: sky above the horizon, lit ground and the tree's shadow
/// below it, bark and leaves inside the tree's box.
fn check_world(r: &Rendered, name: &str) {
    let img = &r.img;
    let sky = [0x87, 0xce, 0xeb];
    let ground = [151, 219, 113];
    let shadow = [65, 94, 43];
    assert!(
        near(img.get_pixel(3, 3), sky, 2),
        "{name}: top left is {:?}, not sky",
        img.get_pixel(3, 3)
    );
    assert!(
        near(img.get_pixel(W - 3, 3), sky, 2),
        "{name}: top right not sky"
    );
    assert!(
        near(img.get_pixel(3, H - 3), ground, 3),
        "{name}: bottom left is {:?}, not lit ground",
        img.get_pixel(3, H - 3)
    );
    // The shadow lies on the ground under the tree: between the horizon and the bottom.
    let shadows = count(img, (0, H / 2, W, H), |p| near(p, shadow, 6));
    assert!(shadows > 100, "{name}: only {shadows} shadow pixels");
    let leaf = |p: &image::Rgba<u8>| {
        p[1] > p[0] && p[1] > p[2] && p[1] < 200 && !near(p, shadow, 6) && !near(p, ground, 6)
    };
    let bark = |p: &image::Rgba<u8>| p[0] > p[1] && p[1] > p[2] && p[0] > 40;
    let b = inflate(r.bbox, 0.0);
    let leaves = count(img, b, leaf);
    let barks = count(img, b, bark);
    assert!(
        leaves > 500,
        "{name}: only {leaves} leaf pixels in the tree's box"
    );
    assert!(
        barks > 20,
        "{name}: only {barks} bark pixels in the tree's box"
    );
    // The trunk stands on its root: bark just above the root's projection.
    let (rx, ry) = (r.root.0 as u32, r.root.1 as u32);
    let trunk = count(
        img,
        (
            rx.saturating_sub(2),
            ry.saturating_sub(6),
            rx + 3,
            ry.saturating_sub(1),
        ),
        bark,
    );
    assert!(trunk > 3, "{name}: no trunk above the root at ({rx}, {ry})");
    let outside = count(img, (0, 0, W, (r.bbox.1.max(1.0) - 4.0) as u32), |p| {
        !near(p, sky, 2)
    });
    assert!(
        outside < 20,
        "{name}: {outside} non-sky pixels above the tree"
    );
}

#[test]
fn every_scene_renders_its_content() {
    let gpu = Gpu::new().expect("a wgpu adapter (install mesa-vulkan-drivers for llvmpipe)");
    eprintln!("adapter: {}", gpu.adapter_description());
    let white = [255, 255, 255];
    check_lines(&render(&gpu, SceneId::A1, None), "a1", &[white]);
    check_lines(&render(&gpu, SceneId::A2, None), "a2", &[white]);
    check_lines(
        &render(&gpu, SceneId::B1, None),
        "b1",
        &[[255, 0, 0], [0, 255, 0]],
    );
    check_lines(
        &render(&gpu, SceneId::C1, None),
        "c1",
        &[[255, 0, 0], [0, 255, 0], white],
    );
    check_lines(&render(&gpu, SceneId::D1, Some(2.0)), "d1", &[white]);
    check_world(&render(&gpu, SceneId::B2, None), "b2");
    check_world(&render(&gpu, SceneId::C2, None), "c2");
    check_world(&render(&gpu, SceneId::D2, Some(2.0)), "d2");
}

#[test]
fn the_checks_can_fail() {
    // A world scene seen from behind its tree's box: the box check finds no tree.
    let gpu = Gpu::new().expect("a wgpu adapter");
    let mut r = render(&gpu, SceneId::C2, None);
    r.bbox = (0.0, 0.0, 30.0, 30.0);
    assert!(std::panic::catch_unwind(|| check_world(&r, "moved")).is_err());
    let mut a = render(&gpu, SceneId::A1, None);
    a.bbox = (0.0, 0.0, 40.0, 40.0);
    assert!(std::panic::catch_unwind(|| check_lines(&a, "moved", &[[255, 255, 255]])).is_err());
}

#[test]
fn a_linear_target_stores_the_same_colours() {
    // A window surface may be a non-sRGB format: the shaders then write display colour directly.
    let gpu = Gpu::new().expect("a wgpu adapter");
    let spec = SceneId::C2.spec();
    let trees = spec.grow(2).unwrap();
    let content = spec.content(&trees, 2).unwrap();
    let n = trees[0].tree.skeleton().len();
    let mut images = Vec::new();
    for format in [
        wgpu::TextureFormat::Rgba8UnormSrgb,
        wgpu::TextureFormat::Rgba8Unorm,
    ] {
        let mut off = Offscreen::with_format(&gpu, W, H, format).unwrap();
        let drawn = SceneGpu::new(&off.renderer, &gpu.device, &gpu.queue, &content, n).unwrap();
        images.push(drawn.with_frame(&spec, |f| off.render(&gpu, f)).unwrap());
    }
    let differ = images[0]
        .pixels()
        .zip(images[1].pixels())
        .filter(|(p, q)| (0..3).any(|c| (p[c] as i32 - q[c] as i32).abs() > 8))
        .count();
    // Only anti-aliased edges differ (MSAA resolves in linear light on sRGB targets).
    assert!(differ < (W * H / 20) as usize, "{differ} pixels differ");
    assert!(near(images[1].get_pixel(3, 3), [0x87, 0xce, 0xeb], 1));
    assert!(near(images[1].get_pixel(3, H - 3), [151, 219, 113], 2));
}

#[test]
fn preview_frames_any_tree() {
    let gpu = Gpu::new().expect("a wgpu adapter");
    let g = sylva::preset::get("fan-tree").unwrap();
    let d = sylva::lsystem::derive(
        &g,
        &sylva::lsystem::RewriteOptions::new(5, sylva::lsystem::Mode::Deterministic),
    )
    .unwrap();
    let sk = sylva::turtle::interpret(&d.symbols, &sylva::turtle::TurtleParams::of(&g)).unwrap();
    let mesh = sylva::mesh::build(&sk, g.alpha as f32, &Default::default()).unwrap();
    let img = sylva_render::preview(&gpu, &mesh, sk.len(), W, H).unwrap();
    if let Ok(dir) = std::env::var("SYLVA_TEST_OUT") {
        img.save(format!("{dir}/preview.png")).unwrap();
    }
    assert!(near(img.get_pixel(3, 3), [0x87, 0xce, 0xeb], 2));
    assert!(near(img.get_pixel(3, H - 3), [151, 219, 113], 3));
    let centre = count(&img, (W / 3, H / 4, 2 * W / 3, 3 * H / 4), |p| {
        !near(p, [0x87, 0xce, 0xeb], 4) && !near(p, [151, 219, 113], 4)
    });
    assert!(centre > 300, "only {centre} tree pixels in the middle");
}

#[test]
fn the_depth_prepass_gives_the_same_picture() {
    let gpu = Gpu::new().expect("a wgpu adapter");
    let spec = SceneId::C2.spec();
    let trees = spec.grow(4).unwrap();
    let content = spec.content(&trees, 4).unwrap();
    let n = trees[0].tree.skeleton().len();
    let mut off = Offscreen::new(&gpu, W, H).unwrap();
    let drawn = SceneGpu::new(&off.renderer, &gpu.device, &gpu.queue, &content, n).unwrap();
    let direct = drawn.with_frame(&spec, |f| off.render(&gpu, f)).unwrap();
    off.renderer.set_depth_prepass(true);
    let prepass = drawn.with_frame(&spec, |f| off.render(&gpu, f)).unwrap();
    let differ = direct
        .pixels()
        .zip(prepass.pixels())
        .filter(|(p, q)| (0..3).any(|c| (p[c] as i32 - q[c] as i32).abs() > 24))
        .count();
    // Only where leaves tie in depth may the winner change.
    assert!(differ < (W * H / 200) as usize, "{differ} pixels differ");
}
