//! The bark's seam drawn textured: a straight trunk (one branch, Hermite
//! model, a seam column at u = 0 and u = 1) under a texture whose red and
//! green spell `u` as an angle (cos and sin of 2 pi u, continuous across
//! u = 0/1), seen from the seam's side. Reading `u` back from each pixel
//! across the trunk must give a smooth, one-way sweep through the seam;
//! the same trunk with its seam column's u wrongly 0 (no seam column) must fail.

use glam::Vec3;
use sylva::mesh::{self, MeshOptions, Model, TreeMesh};
use sylva::scene::{Camera, Color, Materials, World};
use sylva::texture::{BarkMaps, Image};
use sylva::Skeleton;
use sylva_render::{Frame, Gpu, Offscreen};

const W: u32 = 320;
const H: u32 = 240;
/// Texels around the texture (the pattern is one period of cos and sin).
const PERIOD: u32 = 256;

/// The trunk: one straight branch 4 units tall, radius 0.6 at the base, 0.5 at the top.
fn trunk() -> (Skeleton, TreeMesh) {
    let mut sk = Skeleton::default();
    sk.push(None, Vec3::ZERO, Vec3::new(0.0, 4.0, 0.0), 0.6, 0.5);
    let opts = MeshOptions::new()
        .with_model(Model::Hermite)
        .with_radial_divisions(12)
        .with_length_divisions(4)
        .with_leaves_density(0);
    let m = mesh::build(&sk, 0.1, &opts).unwrap();
    (sk, m)
}

/// The u-angle pattern: red 0.5 + 0.5 cos(2 pi u), green 0.5 + 0.5 sin(2 pi u)
/// (display values), constant along v; a flat normal map.
fn pattern() -> BarkMaps {
    let mut base = Image::new(PERIOD, 4, [0, 0, 0, 255]);
    for y in 0..4 {
        for x in 0..PERIOD {
            let a = std::f32::consts::TAU * (x as f32 + 0.5) / PERIOD as f32;
            let c = |s: f32| ((0.5 + 0.5 * s) * 255.0).round() as u8;
            base.pixels[(y * PERIOD + x) as usize] = [c(a.cos()), c(a.sin()), 128, 255];
        }
    }
    BarkMaps {
        base_color: base,
        normal: Image::new(1, 1, [128, 128, 255, 255]),
    }
}

/// Where the seam lies: the direction from the axis of the trunk's vertices at u = 0.
fn seam_direction(m: &TreeMesh) -> Vec3 {
    let (i, _) = m
        .bark
        .uvs
        .iter()
        .enumerate()
        .find(|(i, uv)| uv.x == 0.0 && m.bark.positions[*i].y > 1.0)
        .expect("a ring vertex at u = 0");
    let p = m.bark.positions[i];
    Vec3::new(p.x, 0.0, p.z).normalize()
}

/// The trunk drawn under ambient white light alone (each pixel its texel's
/// colour), the camera 1.5 units from the axis along `toward` at mid-height.
fn render(gpu: &Gpu, m: &TreeMesh, joints: usize, toward: Vec3) -> image::RgbaImage {
    let mut off = Offscreen::new(gpu, W, H).unwrap();
    let tex = off
        .renderer
        .upload_textures(&gpu.device, &gpu.queue, Some(&pattern()), None)
        .unwrap();
    let tree = off
        .renderer
        .upload_textured_tree(&gpu.device, m, joints, &tex)
        .unwrap();
    assert_eq!(tree.textured(), (true, false));
    let world = World {
        ambient: Color::WHITE,
        ..World::void()
    };
    let centre = Vec3::new(0.0, 2.0, 0.0);
    let frame = Frame {
        camera: Camera::looking(centre + toward * 1.5, centre),
        world: &world,
        materials: &Materials::default(),
        trees: &[&tree],
        lines: &[],
        points: &[],
    };
    off.render(gpu, &frame).unwrap()
}

/// The `u` a pixel spells (its red and green as cos and sin), if it is on the trunk.
fn u_of(p: &image::Rgba<u8>) -> Option<f32> {
    let (x, y) = (p[0] as f32 / 127.5 - 1.0, p[1] as f32 / 127.5 - 1.0);
    if p[2] < 64 || (x * x + y * y) < 0.25 {
        return None; // the black void, or a colour off the pattern's circle
    }
    Some(y.atan2(x).rem_euclid(std::f32::consts::TAU) / std::f32::consts::TAU)
}

/// The wrapped step from `a` to `b` in u (in -0.5..0.5).
fn step(a: f32, b: f32) -> f32 {
    (b - a + 0.5).rem_euclid(1.0) - 0.5
}

/// Reads `u` across the middle row's trunk pixels (its central 80 %: the
/// silhouette's edges are seen at grazing angles) and checks that it passes
/// through the seam (u near 0 at the centre) in one direction in small steps.
fn check_seam(img: &image::RgbaImage) -> Result<(), String> {
    let y = H / 2;
    let on: Vec<u32> = (0..W)
        .filter(|&x| u_of(img.get_pixel(x, y)).is_some())
        .collect();
    let (Some(&x0), Some(&x1)) = (on.first(), on.last()) else {
        return Err("no trunk on the middle row".into());
    };
    if x1 - x0 < W / 4 {
        return Err(format!("the trunk spans only {} pixels", x1 - x0));
    }
    let cut = (x1 - x0) / 10;
    let us: Vec<f32> = (x0 + cut..=x1 - cut)
        .map(|x| u_of(img.get_pixel(x, y)).ok_or(format!("pixel ({x}, {y}) is off the pattern")))
        .collect::<Result<_, _>>()?;
    let centre = us[us.len() / 2];
    if step(0.0, centre).abs() > 0.05 {
        return Err(format!(
            "the centre reads u = {centre}: the seam is not in view"
        ));
    }
    let steps: Vec<f32> = us.windows(2).map(|w| step(w[0], w[1])).collect();
    // The direction most steps take (u runs one way around the trunk).
    let ahead = steps.iter().filter(|s| **s > 0.0).count();
    let sign = if 2 * ahead >= steps.len() { 1.0 } else { -1.0 };
    // The central 80 % of the visible half spans about 0.4 of u; a facet
    // whose u runs the wrong way adds a whole period to the sweep.
    let sweep = steps.iter().sum::<f32>() * sign;
    let mean = sweep / steps.len() as f32;
    for (k, s) in steps.iter().enumerate() {
        let x = x0 + cut + k as u32;
        if s * sign < -0.005 || s.abs() > 4.0 * mean.abs() + 0.01 {
            return Err(format!(
                "u jumps by {s:.3} at x = {x} (mean step {mean:.4}): {:.3} -> {:.3}",
                us[k],
                us[k + 1]
            ));
        }
    }
    if !(0.2..0.6).contains(&sweep) {
        return Err(format!(
            "u sweeps {sweep:.3} across the trunk, not about 0.4"
        ));
    }
    Ok(())
}

#[test]
fn the_seam_is_invisible_and_a_broken_seam_is_caught() {
    let gpu = Gpu::new().expect("a wgpu adapter (install mesa-vulkan-drivers for llvmpipe)");
    let (sk, m) = trunk();
    let toward = seam_direction(&m);
    let img = render(&gpu, &m, sk.len(), toward);
    if let Ok(dir) = std::env::var("SYLVA_TEST_OUT") {
        img.save(format!("{dir}/seam.png")).unwrap();
    }
    check_seam(&img).unwrap();

    // Without a seam column the last facet would run from u = (R-1)/R back
    // to u = 0, squeezing the whole texture into it.
    let mut broken = m.clone();
    for uv in &mut broken.bark.uvs {
        if uv.x == 1.0 {
            uv.x = 0.0;
        }
    }
    assert_ne!(
        broken.bark.uvs, m.bark.uvs,
        "the mesh has a seam column at u = 1"
    );
    let bad = render(&gpu, &broken, sk.len(), toward);
    if let Ok(dir) = std::env::var("SYLVA_TEST_OUT") {
        bad.save(format!("{dir}/seam_broken.png")).unwrap();
    }
    let e = check_seam(&bad).expect_err("a broken seam must show");
    assert!(
        e.contains("jumps") || e.contains("off the pattern") || e.contains("sweeps"),
        "{e}"
    );
    eprintln!("broken seam: {e}");

    // Seen from the opposite side the seam is out of view: the check says so.
    let back = render(&gpu, &m, sk.len(), -toward);
    let e = check_seam(&back).expect_err("the seam is behind the trunk");
    assert!(e.contains("not in view"), "{e}");
}
