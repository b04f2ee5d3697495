//! Tileable noise on a torus: gradient noise on a lattice whose sides are
//! powers of two (indices wrap with a mask), fractal sums of it (fBm), and
//! Worley (cellular) noise over a jittered grid of feature points. Every
//! lattice is filled once from a seeded [`Pcg32`], so sampling is pure
//! arithmetic; coordinates are in lattice cells (`u * nx`, `v * ny`).

use crate::rng::Pcg32;

/// A 32-bit integer hash (a bijective mixer), for per-cell random values.
pub fn hash(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^ (x >> 16)
}

/// [`hash`] of `x` and `salt` as a number in [0, 1).
pub fn hash01(x: u32, salt: u32) -> f32 {
    (hash(x ^ hash(salt)) >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// The largest integer not above `x` (for `|x|` below 2^31), without the
/// library call `f32::floor` becomes on x86-64 without SSE4.1.
#[inline]
pub fn floor(x: f32) -> i32 {
    let i = x as i32;
    i - i32::from(x < i as f32)
}

/// The lattice cell of `x` and the position in it: `(i, x - i)` with the
/// fraction in [0, 1] (1 only where `x` is an integer, taken as the end of
/// the cell below: interpolation is continuous there, so the value is the
/// same), for `|x|` below 2^21. Found by rounding with the float adder,
/// cheaper than a checked float-to-integer conversion per lookup.
#[inline(always)]
pub fn lattice(x: f32) -> (i32, f32) {
    // 1.5 * 2^23: adding it leaves `x - 0.5` rounded to an integer in the
    // mantissa's low bits.
    const MAGIC: f32 = 12_582_912.0;
    let r = (x - 0.5) + MAGIC;
    let i = r.to_bits() as i32 - MAGIC.to_bits() as i32;
    (i, x - (r - MAGIC))
}

/// Smoothstep of `x` between `a` and `b` (0 below, 1 above).
///
/// Multiplies by the reciprocal of `b - a`, which folds to a constant
/// where the edges are constants: no division per pixel.
#[inline(always)]
pub fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) * (1.0 / (b - a))).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Linear interpolation between colours.
pub fn mix(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// A colour's channels times `k`.
pub fn scale(c: [f32; 3], k: f32) -> [f32; 3] {
    [c[0] * k, c[1] * k, c[2] * k]
}

/// `x` in [0, 1] (clamped) as an 8-bit channel, rounded to nearest.
#[inline(always)]
pub fn quantize(x: f32) -> u8 {
    // Adding 1.5 * 2^23 rounds to an integer held in the low mantissa bits,
    // without the checks of a saturating float-to-integer conversion.
    const MAGIC: f32 = 12_582_912.0;
    (x.clamp(0.0, 1.0) * 255.0 + MAGIC)
        .to_bits()
        .wrapping_sub(MAGIC.to_bits()) as u8
}

/// An sRGB colour in [0, 1] as opaque 8-bit channels.
#[inline(always)]
pub fn to_rgba8(c: [f32; 3], alpha: f32) -> [u8; 4] {
    [
        quantize(c[0]),
        quantize(c[1]),
        quantize(c[2]),
        quantize(alpha),
    ]
}

/// Gradient noise with period `nx` across and `ny` down (powers of two).
pub struct Gradient {
    mask_x: u32,
    mask_y: u32,
    shift: u32,
    grads: Vec<[f32; 2]>,
}

impl Gradient {
    /// A lattice of `nx x ny` random unit gradients from `rng`.
    pub fn new(nx: u32, ny: u32, rng: &mut Pcg32) -> Gradient {
        debug_assert!(nx.is_power_of_two() && ny.is_power_of_two());
        let grads = (0..nx * ny)
            .map(|_| {
                let a = rng.range_f32(0.0, std::f32::consts::TAU);
                [a.cos(), a.sin()]
            })
            .collect();
        Gradient {
            mask_x: nx - 1,
            mask_y: ny - 1,
            shift: nx.trailing_zeros(),
            grads,
        }
    }

    /// The noise at lattice coordinates `(x, y)`, about in [-1, 1].
    #[inline(always)]
    pub fn at(&self, x: f32, y: f32) -> f32 {
        let (xf, yf) = (floor(x), floor(y));
        let (fx, fy) = (x - xf as f32, y - yf as f32);
        let x0 = (xf as u32) & self.mask_x;
        let y0 = (yf as u32) & self.mask_y;
        let x1 = (x0 + 1) & self.mask_x;
        let y1 = (y0 + 1) & self.mask_y;
        let g = |xi: u32, yi: u32, dx: f32, dy: f32| {
            let [gx, gy] = self.grads[((yi << self.shift) | xi) as usize];
            gx * dx + gy * dy
        };
        let n00 = g(x0, y0, fx, fy);
        let n10 = g(x1, y0, fx - 1.0, fy);
        let n01 = g(x0, y1, fx, fy - 1.0);
        let n11 = g(x1, y1, fx - 1.0, fy - 1.0);
        let fade = |t: f32| t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
        let (sx, sy) = (fade(fx), fade(fy));
        let a = n00 + (n10 - n00) * sx;
        let b = n01 + (n11 - n01) * sx;
        1.4 * (a + (b - a) * sy)
    }
}

/// Fractal sum of gradient noise: each octave doubles both periods and
/// halves the amplitude; tileable because every period divides the next.
pub struct Fbm {
    /// Each octave's lattice, amplitude and periods (cells across, down).
    octaves: Vec<(Gradient, f32, f32, f32)>,
    norm: f32,
}

impl Fbm {
    /// `octaves` octaves, the first of period `nx x ny`, from `seed`'s
    /// stream `stream`.
    pub fn new(nx: u32, ny: u32, octaves: u32, seed: u64, stream: u64) -> Fbm {
        let mut rng = Pcg32::new(seed, stream);
        let mut amp = 1.0;
        let mut norm = 0.0;
        let octaves = (0..octaves)
            .map(|k| {
                let (kx, ky) = (nx << k, ny << k);
                let o = (Gradient::new(kx, ky, &mut rng), amp, kx as f32, ky as f32);
                norm += amp;
                amp *= 0.5;
                o
            })
            .collect();
        Fbm {
            octaves,
            norm: 1.0 / norm,
        }
    }

    /// The sum at texture coordinates `(u, v)` (period 1 in both), about in
    /// [-1, 1]; the first octave's lattice spans `nx x ny` cells.
    #[inline]
    pub fn at(&self, u: f32, v: f32) -> f32 {
        let mut s = 0.0;
        for (g, amp, nx, ny) in &self.octaves {
            s += amp * g.at(u * nx, v * ny);
        }
        s * self.norm
    }
}

impl Fbm {
    /// The finest octave's lattice: cells across and down.
    pub fn finest(&self) -> (u32, u32) {
        let (g, _, nx, ny) = self.octaves.last().expect("at least one octave");
        debug_assert_eq!(g.mask_x + 1, *nx as u32);
        (*nx as u32, *ny as u32)
    }
}

/// A smooth periodic field tabulated on a grid and read back by bilinear
/// interpolation: a fraction of the cost of evaluating it per pixel.
///
/// Each cell keeps its four corners side by side, so a lookup is one index
/// and one 16-byte load: textures read several grids per pixel.
pub struct Grid {
    /// Cells across and down (powers of two) as floats, for scaling.
    wf: f32,
    hf: f32,
    mask_x: u32,
    mask_y: u32,
    shift: u32,
    /// Per cell, row-major: its corners `[(0,0), (1,0), (0,1), (1,1)]`.
    cells: Vec<[f32; 4]>,
}

/// Grid samples per cell of a field's finest lattice.
const SAMPLES_PER_CELL: u32 = 4;

impl Grid {
    /// `field` tabulated for a texture of `size` pixels a side: four samples
    /// per cell of its finest lattice, never more than one per pixel.
    pub fn of(field: &Fbm, size: u32) -> Grid {
        use rayon::prelude::*;
        let (fx, fy) = field.finest();
        let w = (fx * SAMPLES_PER_CELL).min(size);
        let h = (fy * SAMPLES_PER_CELL).min(size);
        debug_assert!(w.is_power_of_two() && h.is_power_of_two());
        let (wu, hu) = (w as usize, h as usize);
        let mut values = vec![0f32; wu * hu];
        values.par_chunks_mut(wu).enumerate().for_each(|(j, row)| {
            let v = j as f32 / h as f32;
            for (i, x) in row.iter_mut().enumerate() {
                *x = field.at(i as f32 / w as f32, v);
            }
        });
        let at = |i: usize, j: usize| values[(j % hu) * wu + i % wu];
        let cells = (0..wu * hu)
            .map(|k| {
                let (i, j) = (k % wu, k / wu);
                [at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)]
            })
            .collect();
        Grid {
            wf: w as f32,
            hf: h as f32,
            mask_x: w - 1,
            mask_y: h - 1,
            shift: w.trailing_zeros(),
            cells,
        }
    }

    /// The field at texture coordinates `(u, v)` (period 1 in both).
    #[inline(always)]
    pub fn at(&self, u: f32, v: f32) -> f32 {
        let (xf, tx) = lattice(u * self.wf);
        let (yf, ty) = lattice(v * self.hf);
        let i =
            ((((yf as u32) & self.mask_y) << self.shift) | ((xf as u32) & self.mask_x)) as usize;
        debug_assert!(i < self.cells.len());
        // SAFETY: the row is masked below the height and the column below
        // the width, both powers of two with `width << shift`, so `i` is
        // below `width * height`, the number of cells.
        let [c00, c10, c01, c11] = unsafe { *self.cells.get_unchecked(i) };
        let a = c00 + (c10 - c00) * tx;
        let b = c01 + (c11 - c01) * tx;
        a + (b - a) * ty
    }
}

/// What [`Worley::at`] finds near a point.
#[derive(Clone, Copy, Debug)]
pub struct Cell {
    /// Distance to the nearest feature point, in cells.
    pub f1: f32,
    /// Distance to the second nearest.
    pub f2: f32,
    /// The nearest point's cell (an index, the same across the wrap).
    pub id: u32,
}

/// Worley noise: one jittered feature point per cell of an `nx x ny` grid
/// (powers of two) on the torus.
pub struct Worley {
    nx: u32,
    ny: u32,
    points: Vec<[f32; 2]>,
}

impl Worley {
    /// A grid of `nx x ny` cells, each point jittered by up to `jitter`
    /// (0 to 1) of a cell from its centre, from `seed`'s stream `stream`.
    pub fn new(nx: u32, ny: u32, jitter: f32, seed: u64, stream: u64) -> Worley {
        debug_assert!(nx.is_power_of_two() && ny.is_power_of_two());
        let mut rng = Pcg32::new(seed, stream);
        let points = (0..nx * ny)
            .map(|_| {
                let x = 0.5 + jitter * (rng.next_f32() - 0.5);
                let y = 0.5 + jitter * (rng.next_f32() - 0.5);
                [x, y]
            })
            .collect();
        Worley { nx, ny, points }
    }

    /// The nearest two points to texture coordinates `(u, v)`, distances
    /// measured in cells with the vertical offset weighted by `ky` (above
    /// 1: features flattened vertically).
    #[inline]
    pub fn at(&self, u: f32, v: f32, ky: f32) -> Cell {
        let (cx, fx) = lattice(u * self.nx as f32);
        let (cy, fy) = lattice(v * self.ny as f32);
        let (mx, my) = (self.nx as i32 - 1, self.ny as i32 - 1);
        let ky2 = ky * ky;
        let (mut b1, mut b2, mut best) = (f32::MAX, f32::MAX, 0);
        for j in -1..=1 {
            let row = (((cy + j) & my) as u32) * self.nx;
            // Offsets from the point's own cell's corner.
            let oy = fy - j as f32;
            for i in -1..=1 {
                let id = row + ((cx + i) & mx) as u32;
                debug_assert!((id as usize) < self.points.len());
                // SAFETY: the row is masked below `ny` and the column below
                // `nx`, so `id` is below `nx * ny`, the number of points.
                let p = unsafe { *self.points.get_unchecked(id as usize) };
                let dx = (fx - i as f32) - p[0];
                let dy = oy - p[1];
                let dd = dx * dx + dy * dy * ky2;
                // Selects rather than branches: which point is nearer is
                // random, so branches on it would be mispredicted often.
                let nearer = dd < b1;
                b2 = if nearer { b1 } else { b2.min(dd) };
                b1 = if nearer { dd } else { b1 };
                best = if nearer { id } else { best };
            }
        }
        Cell {
            f1: b1.sqrt(),
            f2: b2.sqrt(),
            id: best,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantize_rounds_and_clamps() {
        for (x, q) in [
            (-1.0, 0),
            (0.0, 0),
            (0.5 / 255.0 - 1e-4, 0),
            (0.4, 102),
            (1.0, 255),
            (7.0, 255),
        ] {
            assert_eq!(quantize(x), q, "{x}");
        }
        for k in 0..=255u32 {
            assert_eq!(quantize(k as f32 / 255.0), k as u8);
        }
    }

    #[test]
    fn lattice_cells_hold_their_point() {
        for x in [
            -2.5f32, -2.0, -0.3, -0.0, 0.0, 0.7, 1.0, 3.999, 1023.75, -1e5, 1e6,
        ] {
            let (i, t) = lattice(x);
            assert!((0.0..=1.0).contains(&t), "{x}: {t}");
            assert_eq!(i as f32 + t, x, "{x}");
            assert!(
                i == x.floor() as i32 || (t == 1.0 && i == x as i32 - 1),
                "{x}: {i}"
            );
        }
    }

    #[test]
    fn floor_matches_the_library() {
        for x in [-2.5f32, -2.0, -0.3, -0.0, 0.0, 0.7, 1.0, 3.999, 1e6, -1e6] {
            assert_eq!(floor(x), x.floor() as i32, "{x}");
        }
    }

    #[test]
    fn noise_wraps_with_its_period() {
        let f = Fbm::new(4, 2, 4, 9, 1);
        let w = Worley::new(8, 4, 1.0, 9, 2);
        for k in 0..50 {
            let (u, v) = (k as f32 * 0.0193, k as f32 * 0.0311);
            for (du, dv) in [(1.0, 0.0), (0.0, 1.0), (-1.0, 2.0)] {
                assert!((f.at(u, v) - f.at(u + du, v + dv)).abs() < 1e-4);
                let (a, b) = (w.at(u, v, 1.5), w.at(u + du, v + dv, 1.5));
                assert_eq!(a.id, b.id);
                assert!((a.f1 - b.f1).abs() < 1e-3 && (a.f2 - b.f2).abs() < 1e-3);
            }
        }
    }

    #[test]
    fn grids_follow_their_field_and_wrap() {
        let f = Fbm::new(4, 2, 3, 5, 1);
        let g = Grid::of(&f, 256);
        let mut worst = 0f32;
        for k in 0..400 {
            let (u, v) = (k as f32 * 0.0171 % 1.0, k as f32 * 0.0437 % 1.0);
            worst = worst.max((g.at(u, v) - f.at(u, v)).abs());
            assert!((g.at(u, v) - g.at(u + 1.0, v - 1.0)).abs() < 1e-4);
        }
        assert!(worst < 0.05, "bilinear error {worst}");
    }

    #[test]
    fn noise_varies_and_stays_in_range() {
        let f = Fbm::new(4, 4, 5, 3, 1);
        let vals: Vec<f32> = (0..4096)
            .map(|k| f.at((k % 64) as f32 / 64.0, (k / 64) as f32 / 64.0))
            .collect();
        let mean = vals.iter().sum::<f32>() / vals.len() as f32;
        let var = vals.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / vals.len() as f32;
        assert!(vals.iter().all(|x| x.abs() <= 1.5), "in range");
        assert!(
            mean.abs() < 0.15 && var > 0.02,
            "mean {mean}, variance {var}"
        );
    }
}
