//! Where a frame's time goes: C2 at a given size with parts of the world
//! turned off. `cargo run -p sylva-render --example frame_cost -- 1920 1080`

use std::time::Instant;
use sylva::scene::SceneId;
use sylva_render::{Gpu, Offscreen, SceneGpu};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<u32> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let (w, h) = (
        *args.first().unwrap_or(&1920),
        *args.get(1).unwrap_or(&1080),
    );
    let gpu = Gpu::new()?;
    println!("adapter: {}", gpu.adapter_description());
    let base = SceneId::C2.spec();
    let trees = base.grow(0)?;
    let content = base.content(&trees, 0)?;
    let n = trees[0].skeleton.len();
    let samples = *args.get(2).unwrap_or(&4);
    let mut off = Offscreen::with_samples(&gpu, w, h, sylva_render::OFFSCREEN_FORMAT, samples)?;
    println!("{w}x{h}, {samples} samples");
    let drawn = SceneGpu::new(&off.renderer, &gpu.device, &gpu.queue, &content, n)?;
    let empty = sylva::scene::SceneContent::default();
    let nothing = SceneGpu::new(&off.renderer, &gpu.device, &gpu.queue, &empty, 1)?;
    let variants: Vec<(&str, Box<dyn Fn(&mut sylva::scene::SceneSpec)>)> = vec![
        ("full", Box::new(|_| {})),
        (
            "no shadow map",
            Box::new(|s| s.world.sun.as_mut().unwrap().shadow = None),
        ),
        ("no ground", Box::new(|s| s.world.ground = None)),
        ("no sun", Box::new(|s| s.world.sun = None)),
    ];
    for (name, f) in &variants {
        let mut spec = base.clone();
        f(&mut spec);
        for (what, d) in [("tree", &drawn), ("no tree", &nothing)] {
            d.with_frame(&spec, |fr| off.draw(&gpu, fr))?;
            let t = Instant::now();
            let k = 3;
            for _ in 0..k {
                d.with_frame(&spec, |fr| off.draw(&gpu, fr))?;
            }
            println!(
                "{name:>14} {what:>8}: {:.1} ms",
                t.elapsed().as_secs_f64() * 1e3 / k as f64
            );
        }
    }
    Ok(())
}
