//! Bark: a height field and a base colour from tileable noise per style,
//! and the normal map from the same height field (Sobel on the torus).

use super::noise::{hash01, mix, quantize, scale, smoothstep, to_rgba8, Fbm, Grid, Worley};
use super::{validate_size, BarkMaps, BarkStyle, Image};
use rayon::prelude::*;

/// One style's pattern over texture coordinates, period 1 in both.
trait Pattern: Sync {
    /// Height (about 0 in the deepest crack to 1 on top) and sRGB colour.
    fn at(&self, u: f32, v: f32) -> (f32, [f32; 3]);
    /// Relief depth: height 1 in texture widths, which sets the normals' slope.
    fn depth(&self) -> f32;
}

/// Fractal noise of `octaves` octaves from an `nx x ny` lattice, seed
/// `seed`, stream `stream`, tabulated for a texture of `size` pixels.
fn field(nx: u32, ny: u32, octaves: u32, seed: u64, stream: u64, size: u32) -> Grid {
    Grid::of(&Fbm::new(nx, ny, octaves, seed, stream), size)
}

/// The bark maps of `style`, `size x size` pixels, tileable in both
/// directions, made from `seed`.
///
/// Panics unless `size` passes [`validate_size`].
pub fn bark(style: BarkStyle, size: u32, seed: u64) -> BarkMaps {
    if let Err(e) = validate_size("size", size) {
        panic!("{e}");
    }
    let pattern: Box<dyn Pattern> = match style {
        BarkStyle::Smooth => Box::new(Smooth::new(seed, size)),
        BarkStyle::Furrowed => Box::new(Furrowed::new(seed, size)),
        BarkStyle::Plated => Box::new(Plated::new(seed, size)),
    };
    let n = size as usize;
    let inv = 1.0 / size as f32;
    let mut height = vec![0f32; n * n];
    let mut color = vec![[0u8; 4]; n * n];
    height
        .par_chunks_mut(n)
        .zip(color.par_chunks_mut(n))
        .enumerate()
        .for_each(|(y, (hrow, crow))| {
            let v = (y as f32 + 0.5) * inv;
            for (x, (h, c)) in hrow.iter_mut().zip(crow.iter_mut()).enumerate() {
                let (hh, cc) = pattern.at((x as f32 + 0.5) * inv, v);
                *h = hh;
                *c = to_rgba8(cc, 1.0);
            }
        });
    BarkMaps {
        base_color: Image {
            width: size,
            height: size,
            pixels: color,
        },
        normal: normal_map(&height, size, pattern.depth()),
    }
}

/// The tangent-space normal map (glTF convention, see the module) of a
/// square, tileable height field of `size x size`, `depth` texture widths
/// deep at height 1; the Sobel kernel wraps at the edges.
fn normal_map(height: &[f32], size: u32, depth: f32) -> Image {
    let n = size as usize;
    let mask = n - 1;
    // Sobel's sum weighs 8 pixel steps; one pixel is 1 / size of the texture.
    let k = depth * size as f32 / 8.0;
    let mut pixels = vec![[0u8; 4]; n * n];
    pixels.par_chunks_mut(n).enumerate().for_each(|(y, row)| {
        let up = &height[((y + n - 1) & mask) * n..][..n];
        let mid = &height[y * n..][..n];
        let down = &height[((y + 1) & mask) * n..][..n];
        for (x, p) in row.iter_mut().enumerate() {
            let (l, r) = ((x + n - 1) & mask, (x + 1) & mask);
            let du = (up[r] + 2.0 * mid[r] + down[r]) - (up[l] + 2.0 * mid[l] + down[l]);
            let dv = (down[l] + 2.0 * down[x] + down[r]) - (up[l] + 2.0 * up[x] + up[r]);
            // Surface z = depth * h; +Y is toward -v, so its slope flips sign.
            let (nx, ny) = (-k * du, k * dv);
            let len = (nx * nx + ny * ny + 1.0).sqrt().recip();
            let q = |c: f32| quantize(c * len * 0.5 + 0.5);
            *p = [q(nx), q(ny), q(1.0), 255];
        }
    });
    Image {
        width: size,
        height: size,
        pixels,
    }
}

/// Beech: smooth grey bark, mottled, with small horizontal lenticels.
struct Smooth {
    mottle: Grid,
    patches: Grid,
    lenticels: Worley,
    bands: Grid,
    grain: Grid,
}

impl Smooth {
    fn new(seed: u64, size: u32) -> Smooth {
        Smooth {
            mottle: field(2, 2, 5, seed, 101, size),
            patches: field(4, 4, 3, seed, 102, size),
            lenticels: Worley::new(16, 32, 0.8, seed, 103),
            bands: field(2, 16, 2, seed, 104, size),
            grain: field(32, 32, 2, seed, 105, size),
        }
    }
}

impl Pattern for Smooth {
    fn at(&self, u: f32, v: f32) -> (f32, [f32; 3]) {
        let m = self.mottle.at(u, v);
        let mut col = mix(
            [0.42, 0.43, 0.41],
            [0.72, 0.72, 0.70],
            (0.55 + 1.1 * m).clamp(0.0, 1.0),
        );
        let p = self.patches.at(u, v);
        col = mix(col, [0.52, 0.56, 0.45], 0.6 * smoothstep(0.2, 0.45, p));
        col = mix(col, [0.36, 0.37, 0.35], 0.5 * smoothstep(0.3, 0.55, -p));
        let c = self.lenticels.at(u, v, 5.0);
        let lent = if hash01(c.id, 3) < 0.4 {
            let r = 0.15 + 0.15 * hash01(c.id, 4);
            1.0 - smoothstep(0.6 * r, r, c.f1)
        } else {
            0.0
        };
        col = mix(col, [0.30, 0.28, 0.26], 0.75 * lent);
        let b = self.bands.at(u, v);
        let g = self.grain.at(u, v);
        col = scale(col, 1.0 + 0.04 * g + 0.05 * b);
        (0.5 + 0.2 * m + 0.12 * b + 0.25 * lent + 0.04 * g, col)
    }
    fn depth(&self) -> f32 {
        0.004
    }
}

/// Oak: deep vertical furrows between long ridges that split and merge,
/// broken by small cross cracks.
struct Furrowed {
    warp: Grid,
    ridges: Grid,
    cracks: Grid,
    breaks: Grid,
    fibre: Grid,
    mottle: Grid,
}

impl Furrowed {
    fn new(seed: u64, size: u32) -> Furrowed {
        Furrowed {
            warp: field(4, 4, 3, seed, 201, size),
            // Eight times as many cells across as down: the zero lines of
            // this noise, the furrows, run along the branch.
            ridges: field(16, 2, 3, seed, 202, size),
            cracks: field(4, 32, 2, seed, 203, size),
            breaks: field(8, 8, 2, seed, 206, size),
            fibre: field(64, 4, 3, seed, 204, size),
            mottle: field(2, 2, 3, seed, 205, size),
        }
    }
}

impl Pattern for Furrowed {
    fn at(&self, u: f32, v: f32) -> (f32, [f32; 3]) {
        let uu = u + 0.012 * self.warp.at(u, v);
        let vv = v + 0.03 * self.warp.at(u + 0.5, v + 0.5);
        let r = self.ridges.at(uu, vv).abs();
        let s = smoothstep(0.02, 0.3, r);
        let ridge = 1.0 - (1.0 - s) * (1.0 - s) * (1.0 - s);
        // Cross cracks: zero lines of a noise stretched across, only in places.
        let open = smoothstep(0.0, 0.3, self.breaks.at(uu, vv));
        let crack = open * (1.0 - smoothstep(0.0, 0.06, self.cracks.at(uu, vv).abs()));
        let f = self.fibre.at(uu, vv);
        let h = (ridge * (1.0 - 0.55 * crack * ridge) + 0.07 * f).clamp(0.0, 1.0);
        let mut col = if h < 0.5 {
            mix([0.13, 0.11, 0.09], [0.34, 0.29, 0.24], h * 2.0)
        } else {
            mix([0.34, 0.29, 0.24], [0.54, 0.52, 0.48], h * 2.0 - 1.0)
        };
        let m = self.mottle.at(u, v);
        col = mix(
            col,
            [0.44, 0.47, 0.39],
            0.45 * smoothstep(0.2, 0.5, m) * ridge,
        );
        (h, scale(col, 0.92 + 0.12 * m + 0.12 * f))
    }
    fn depth(&self) -> f32 {
        0.025
    }
}

/// Pine: irregular plates, elongated along the branch, between dark cracks
/// of varying width; each plate is a stack of flakes, weathered grey on top
/// and reddish-orange where a flake has come off.
struct Plated {
    warp: Grid,
    plates: Worley,
    flakes: Worley,
    width: Grid,
    grain: Grid,
    mottle: Grid,
}

impl Plated {
    fn new(seed: u64, size: u32) -> Plated {
        Plated {
            warp: field(4, 4, 3, seed, 301, size),
            plates: Worley::new(8, 4, 1.0, seed, 302),
            flakes: Worley::new(32, 16, 1.0, seed, 303),
            width: field(8, 8, 2, seed, 306, size),
            grain: field(64, 16, 2, seed, 304, size),
            mottle: field(4, 4, 2, seed, 305, size),
        }
    }
}

impl Pattern for Plated {
    fn at(&self, u: f32, v: f32) -> (f32, [f32; 3]) {
        let uu = u + 0.035 * self.warp.at(u, v);
        let vv = v + 0.035 * self.warp.at(u + 0.5, v + 0.5);
        let c = self.plates.at(uu, vv, 0.7);
        let e = c.f2 - c.f1;
        let cw = 0.06 + 0.1 * (0.5 + 0.5 * self.width.at(uu, vv)).clamp(0.0, 1.0);
        let crack = 1.0 - smoothstep(0.3 * cw, cw, e);
        let rim = smoothstep(0.3 * cw, 0.45, e);
        let fl = self.flakes.at(uu + 0.013 * c.id as f32, vv, 0.8);
        let layer = hash01(fl.id, 7);
        let step = smoothstep(0.0, 0.08, fl.f2 - fl.f1);
        let g = self.grain.at(uu, vv);
        let h = (0.25 + 0.5 * rim + 0.2 * layer * step + 0.04 * g) * (1.0 - crack);
        let tone = hash01(c.id, 2);
        let fresh = mix([0.56, 0.28, 0.15], [0.74, 0.42, 0.24], tone);
        let weathered = mix([0.42, 0.35, 0.30], [0.55, 0.48, 0.42], tone);
        let grey = smoothstep(0.1, 0.6, self.mottle.at(uu, vv) + 0.25 * (layer - 0.5));
        let mut col = mix(fresh, weathered, 0.8 * grey);
        col = scale(
            col,
            (0.82 + 0.18 * step) * (0.94 + 0.12 * layer) * (1.0 + 0.1 * g) * (0.8 + 0.25 * rim),
        );
        (h, mix(col, [0.08, 0.05, 0.04], crack))
    }
    fn depth(&self) -> f32 {
        0.02
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_follow_the_gltf_convention_and_wrap() {
        let n = 64usize;
        let wave = |t: usize| (std::f32::consts::TAU * t as f32 / n as f32).sin();
        // Rising toward +u at column 0: the normal leans toward -u (red below 128).
        let across: Vec<f32> = (0..n * n).map(|i| wave(i % n)).collect();
        let img = normal_map(&across, n as u32, 0.1);
        let [r, g, b, _] = img.get(0, 10);
        assert!(
            r < 110 && (126..=130).contains(&g) && b > 200,
            "{r} {g} {b}"
        );
        // Its mirror at the wrap: falling at column n/2, leaning toward +u.
        assert!(img.get(n as u32 / 2, 10)[0] > 146);
        // Rising toward +v (down the rows) at row 0: leaning toward -v, which
        // is +Y, so green above 128.
        let down: Vec<f32> = (0..n * n).map(|i| wave(i / n)).collect();
        let [r, g, _, _] = normal_map(&down, n as u32, 0.1).get(10, 0);
        assert!(g > 146 && (126..=130).contains(&r), "{r} {g}");
        // A flat field points straight out.
        assert_eq!(
            normal_map(&vec![0.3; n * n], n as u32, 0.01).get(5, 5),
            [128, 128, 255, 255]
        );
    }
}
