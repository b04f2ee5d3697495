//! Sylva's procedural textures on one contact sheet: for each bark style
//! its base colour, its normal map and the two lit together on a tube (the
//! map repeated twice around it), then the three leaf atlases over a
//! checkerboard (so alpha shows).
//!
//! `cargo run --release -p sylva-trees --example textures -- docs/textures.png`

use std::path::{Path, PathBuf};
use sylva::texture::{self, BarkMaps, BarkStyle, Image, LeafForm};

/// The contact sheet: three columns of `tile x tile` pixels, a row per bark
/// style and a row of leaf atlases, every texture made from `seed`.
pub fn contact_sheet(tile: u32, seed: u64) -> Image {
    let mut sheet = Image::new(3 * tile, 4 * tile, [0, 0, 0, 255]);
    for (row, style) in BarkStyle::ALL.into_iter().enumerate() {
        let maps = texture::bark(style, tile, seed);
        let y = row as u32 * tile;
        paste(&mut sheet, &maps.base_color, 0, y);
        paste(&mut sheet, &maps.normal, tile, y);
        paste(&mut sheet, &tube(&maps, tile), 2 * tile, y);
    }
    for (col, form) in LeafForm::ALL.into_iter().enumerate() {
        let atlas = texture::leaf_atlas(form, tile, seed);
        paste(
            &mut sheet,
            &over_checkers(&atlas.image),
            col as u32 * tile,
            3 * tile,
        );
    }
    sheet
}

/// Copies `img` into `sheet` with its top left corner at `(x0, y0)`.
fn paste(sheet: &mut Image, img: &Image, x0: u32, y0: u32) {
    for y in 0..img.height {
        for x in 0..img.width {
            let i = ((y0 + y) * sheet.width + x0 + x) as usize;
            sheet.pixels[i] = img.get(x, y);
        }
    }
}

/// A vertical cylinder seen from the front, `size` pixels square, its
/// surface the bark's colour lit through its normal map by a light from
/// the upper left (the map's +X along +u around the tube, +Y up the tube).
fn tube(maps: &BarkMaps, size: u32) -> Image {
    let mut out = Image::new(size, size, [30, 30, 34, 255]);
    let r = 0.45 * size as f32;
    let c = 0.5 * size as f32;
    // Two repeats around the whole tube: texels about square on screen.
    let turn = std::f32::consts::PI * r;
    let light = {
        let l = [-0.55f32, 0.45, 0.7];
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        l.map(|x| x / n)
    };
    let w = maps.base_color.width as f32;
    for y in 0..size {
        for x in 0..size {
            let xn = (x as f32 + 0.5 - c) / r;
            if xn.abs() >= 1.0 {
                continue;
            }
            let theta = xn.asin();
            let u = (theta + std::f32::consts::FRAC_PI_2) * r / turn;
            let v = y as f32 / turn;
            let tx = ((u.fract() * w) as u32).min(w as u32 - 1);
            let ty = ((v.fract() * w) as u32).min(w as u32 - 1);
            let albedo = maps.base_color.get(tx, ty);
            let m = maps.normal.get(tx, ty);
            let [nx, ny, nz] = [m[0], m[1], m[2]].map(|c| c as f32 / 127.5 - 1.0);
            let (s, co) = theta.sin_cos();
            // Tangent (+u), bitangent (+Y, up the tube) and the surface normal.
            let n = [nx * co + nz * s, ny, -nx * s + nz * co];
            let lambert = (n[0] * light[0] + n[1] * light[1] + n[2] * light[2]).max(0.0);
            let k = 0.2 + 0.9 * lambert;
            let i = (y * size + x) as usize;
            out.pixels[i] = [0, 1, 2, 3].map(|j| {
                if j == 3 {
                    255
                } else {
                    (albedo[j] as f32 * k).min(255.0) as u8
                }
            });
        }
    }
    out
}

/// `img` composited over a light checkerboard by its alpha.
fn over_checkers(img: &Image) -> Image {
    let mut out = img.clone();
    for y in 0..img.height {
        for x in 0..img.width {
            let p = img.get(x, y);
            let bg = if (x / 16 + y / 16) % 2 == 0 {
                235.0
            } else {
                200.0
            };
            let a = p[3] as f32 / 255.0;
            let i = (y * img.width + x) as usize;
            let [r, g, b] = [0, 1, 2].map(|j| (p[j] as f32 * a + bg * (1.0 - a)) as u8);
            out.pixels[i] = [r, g, b, 255];
        }
    }
    out
}

/// Writes the sheet (tiles of 512 pixels, seed 1) to `path`.
pub fn write_sheet(path: &Path) -> Result<(), sylva::output::OutputError> {
    let png = contact_sheet(512, 1).to_png();
    sylva::output::write_atomic(path, |w| {
        w.write_all(&png).map_err(sylva::output::OutputError::Io)
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args_os()
        .nth(1)
        .map_or(PathBuf::from("docs/textures.png"), PathBuf::from);
    write_sheet(&path)?;
    println!("wrote {}", path.display());
    Ok(())
}
