//! Scene e1, Sylva's textured tree (no reference picture: the assignment's
//! eight are compared with theirs in a1_reference.rs and scenes.rs): it
//! renders, the tree covers a sane share of the picture, its trunk shows
//! the bark texture, its leaves are green and cut by the atlas's alpha in
//! the colour pass (sky between the leaves) and in the shadow pass (lighter
//! shadows than uncut cards), and the wind moves it.

use image::RgbaImage;
use sylva::scene::{Animated, SceneContent, SceneId, SceneSpec};
use sylva_render::{Gpu, Offscreen, SceneGpu};

const W: u32 = 480;
const H: u32 = 270;
const SKY: [u8; 3] = [0x87, 0xce, 0xeb];

fn near(p: &image::Rgba<u8>, c: [u8; 3], tol: i32) -> bool {
    (0..3).all(|i| (p[i] as i32 - c[i] as i32).abs() <= tol)
}

/// `content` drawn as `spec` says, the tree posed by the wind at `time` seconds.
fn draw(
    gpu: &Gpu,
    spec: &SceneSpec,
    content: &SceneContent,
    joints: usize,
    time: Option<(&sylva::scene::GrownTree, f64)>,
) -> RgbaImage {
    let mut off = Offscreen::new(gpu, W, H).unwrap();
    let mut drawn = SceneGpu::new(&off.renderer, &gpu.device, &gpu.queue, content, joints).unwrap();
    if let Some((tree, t)) = time {
        let mut a = Animated::new(tree, &spec.sim).unwrap();
        a.advance_to(t).unwrap();
        drawn.set_pose(&gpu.queue, a.pose()).unwrap();
    }
    drawn.with_frame(spec, |f| off.render(gpu, f)).unwrap()
}

/// Where `x` projects by `spec`'s camera, pixels.
fn project(spec: &SceneSpec, x: glam::Vec3) -> (f32, f32) {
    let q = spec
        .camera
        .view_projection(W as f32 / H as f32)
        .project_point3(x);
    ((q.x * 0.5 + 0.5) * W as f32, (0.5 - q.y * 0.5) * H as f32)
}

fn luminance(p: &image::Rgba<u8>) -> f32 {
    0.2126 * p[0] as f32 + 0.7152 * p[1] as f32 + 0.0722 * p[2] as f32
}

/// The standard deviation of the luminance along the trunk's axis (its
/// first branch, from a tenth to three fifths of its length), and how many
/// of those pixels are bark-coloured (not sky, ground or leaf green).
fn trunk_texture(img: &RgbaImage, spec: &SceneSpec, sk: &sylva::Skeleton) -> (f32, usize) {
    let n = &sk.nodes[0];
    let (a, b) = (project(spec, n.p0), project(spec, n.p1));
    let samples: Vec<&image::Rgba<u8>> = (0..=60)
        .map(|k| {
            let t = 0.1 + 0.5 * k as f32 / 60.0;
            let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            img.get_pixel(x as u32, y as u32)
        })
        .collect();
    let bark = samples
        .iter()
        .filter(|p| !(near(p, SKY, 12) || p[1] > p[0] + 12 && p[1] > p[2] + 12))
        .count();
    let l: Vec<f32> = samples.iter().map(|p| luminance(p)).collect();
    let mean = l.iter().sum::<f32>() / l.len() as f32;
    let var = l.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / l.len() as f32;
    (var.sqrt(), bark)
}

/// Whether `p` is the lit ground's colour in shadow: each channel under
/// 0.8 of `ground`'s.
fn shadowed(p: &image::Rgba<u8>, ground: [u8; 3]) -> bool {
    (0..3).all(|c| (p[c] as f32) < 0.8 * ground[c] as f32) && p[1] > p[0] && p[1] > p[2]
}

/// Pixels inside the tree's projected box that show sky, that are leaf
/// green, and the shadow pixels on the ground (below the horizon, lit
/// ground `ground`).
fn counts(img: &RgbaImage, bbox: (u32, u32, u32, u32), ground: [u8; 3]) -> (usize, usize, usize) {
    let (x0, y0, x1, y1) = bbox;
    let (mut sky, mut green) = (0, 0);
    for y in y0..y1.min(H) {
        for x in x0..x1.min(W) {
            let p = img.get_pixel(x, y);
            if near(p, SKY, 3) {
                sky += 1;
            } else if p[1] > p[0] + 10 && p[1] > p[2] + 10 && !near(p, ground, 8) {
                green += 1;
            }
        }
    }
    let shadow = (H * 6 / 10..H)
        .flat_map(|y| (0..W).map(move |x| (x, y)))
        .filter(|&(x, y)| shadowed(img.get_pixel(x, y), ground))
        .count();
    (sky, green, shadow)
}

#[test]
fn e1_draws_a_textured_tree_with_cut_leaves_in_the_wind() {
    let gpu = Gpu::new().expect("a wgpu adapter (install mesa-vulkan-drivers for llvmpipe)");
    let spec = SceneId::E1.spec();
    assert!(!SceneId::E1.is_assignment());
    let trees = spec.grow(0).unwrap();
    let content = spec.content(&trees, 0).unwrap();
    let tex = content.textures.as_ref().expect("e1 is textured");
    let sk = trees[0].tree.skeleton();
    let joints = sk.len();
    let img = draw(&gpu, &spec, &content, joints, None);
    if let Ok(dir) = std::env::var("SYLVA_TEST_OUT") {
        img.save(format!("{dir}/e1.png")).unwrap();
    }

    // The world: sky in the top corners, the same lit ground in the bottom ones.
    assert!(near(img.get_pixel(2, 2), SKY, 2) && near(img.get_pixel(W - 3, 2), SKY, 2));
    let g = img.get_pixel(2, H - 3);
    let ground = [g[0], g[1], g[2]];
    assert!(near(img.get_pixel(W - 3, H - 3), ground, 2));
    assert!(
        ground[1] > ground[0] + 40 && ground[1] > ground[2] + 40,
        "ground {ground:?}"
    );

    // The tree's projected box, and its share of the picture.
    let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
    for n in &sk.nodes {
        for p in [n.p0, n.p1] {
            let (x, y) = project(&spec, p);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
    }
    let bbox = (
        x0.max(0.0) as u32,
        y0.max(0.0) as u32,
        x1 as u32 + 1,
        y1 as u32 + 1,
    );
    let area = ((bbox.2.min(W) - bbox.0) * (bbox.3.min(H) - bbox.1)) as f64;
    let share = area / (W * H) as f64;
    assert!(
        (0.1..0.9).contains(&share),
        "the tree's box is {share:.2} of the picture"
    );
    let (sky, green, shadow) = counts(&img, bbox, ground);
    let tree_px = area as usize - sky;
    assert!(
        (0.1..0.9).contains(&(tree_px as f64 / area)),
        "{tree_px} of {area} pixels of the tree's box are not sky"
    );
    assert!(green as f64 > 0.05 * area, "only {green} leaf-green pixels");

    // The bark is textured: the trunk's axis varies far more than flat bark's.
    let (spread, bark) = trunk_texture(&img, &spec, sk);
    let flat_content = SceneContent {
        textures: None,
        ..content.clone()
    };
    let flat = draw(&gpu, &spec, &flat_content, joints, None);
    let (flat_spread, _) = trunk_texture(&flat, &spec, sk);
    assert!(bark > 40, "only {bark} of 61 trunk samples are bark");
    assert!(
        spread > 2.0 * flat_spread + 3.0,
        "trunk luminance spread {spread:.1}, flat bark's {flat_spread:.1}"
    );

    // The leaves are cut by the atlas's alpha: opaque cards hide more sky
    // between the leaves and cast more shadow.
    let mut opaque = content.clone();
    let atlas = &mut opaque.textures.as_mut().unwrap().leaves.image;
    atlas.pixels.iter_mut().for_each(|p| p[3] = 255);
    let solid = draw(&gpu, &spec, &opaque, joints, None);
    let (solid_sky, _, solid_shadow) = counts(&solid, bbox, ground);
    assert!(
        sky as f64 > 1.1 * solid_sky as f64 + 100.0,
        "cut leaves show {sky} sky pixels, opaque cards {solid_sky}"
    );
    assert!(
        solid_shadow as f64 > 1.1 * shadow as f64 + 100.0,
        "cut leaves cast {shadow} shadow pixels, opaque cards {solid_shadow}"
    );
    assert_eq!(tex.leaves.cols * tex.leaves.rows, 4);

    // The depth pre-pass cuts the leaves as the colour pass does.
    let mut off = Offscreen::new(&gpu, W, H).unwrap();
    off.renderer.set_depth_prepass(true);
    let drawn = SceneGpu::new(&off.renderer, &gpu.device, &gpu.queue, &content, joints).unwrap();
    let prepass = drawn.with_frame(&spec, |f| off.render(&gpu, f)).unwrap();
    let differ = img
        .pixels()
        .zip(prepass.pixels())
        .filter(|(p, q)| (0..3).any(|c| (p[c] as i32 - q[c] as i32).abs() > 24))
        .count();
    assert!(
        differ < (W * H / 200) as usize,
        "{differ} pixels differ with the pre-pass"
    );

    // The wind moves it.
    let later = draw(&gpu, &spec, &content, joints, Some((&trees[0], 2.0)));
    let moved = img
        .pixels()
        .zip(later.pixels())
        .filter(|(p, q)| p != q)
        .count();
    assert!(moved > 200, "only {moved} pixels changed after 2 s of wind");
}
