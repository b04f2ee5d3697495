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

/// Smoothstep of `x` between `a` and `b` (0 below, 1 above).
pub fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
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

/// An sRGB colour in [0, 1] as opaque 8-bit channels.
pub fn to_rgba8(c: [f32; 3], alpha: f32) -> [u8; 4] {
    let q = |x: f32| (x.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
    [q(c[0]), q(c[1]), q(c[2]), q(alpha)]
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
pub struct Grid {
    w: u32,
    h: u32,
    values: Vec<f32>,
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
        let mut values = vec![0f32; (w * h) as usize];
        values
            .par_chunks_mut(w as usize)
            .enumerate()
            .for_each(|(j, row)| {
                let v = j as f32 / h as f32;
                for (i, x) in row.iter_mut().enumerate() {
                    *x = field.at(i as f32 / w as f32, v);
                }
            });
        Grid { w, h, values }
    }

    /// The field at texture coordinates `(u, v)` (period 1 in both).
    #[inline(always)]
    pub fn at(&self, u: f32, v: f32) -> f32 {
        let x = u * self.w as f32;
        let y = v * self.h as f32;
        let (xf, yf) = (floor(x), floor(y));
        let (tx, ty) = (x - xf as f32, y - yf as f32);
        let (mx, my) = (self.w - 1, self.h - 1);
        let x0 = (xf as u32) & mx;
        let y0 = (yf as u32) & my;
        let (x1, y1) = ((x0 + 1) & mx, (y0 + 1) & my);
        let at = |i: u32, j: u32| self.values[(j * self.w + i) as usize];
        let a = at(x0, y0) + (at(x1, y0) - at(x0, y0)) * tx;
        let b = at(x0, y1) + (at(x1, y1) - at(x0, y1)) * tx;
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
    /// The offset from the nearest point, in cells (unweighted).
    pub d: [f32; 2],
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
        let x = u * self.nx as f32;
        let y = v * self.ny as f32;
        let (cx, cy) = (floor(x), floor(y));
        let (mx, my) = (self.nx as i32 - 1, self.ny as i32 - 1);
        let mut best = Cell {
            f1: f32::MAX,
            f2: f32::MAX,
            id: 0,
            d: [0.0; 2],
        };
        let mut b1 = f32::MAX;
        let mut b2 = f32::MAX;
        for j in -1..=1 {
            let gy = cy + j;
            let row = ((gy & my) as u32) * self.nx;
            for i in -1..=1 {
                let gx = cx + i;
                let id = row + (gx & mx) as u32;
                let p = self.points[id as usize];
                let dx = x - (gx as f32 + p[0]);
                let dy = y - (gy as f32 + p[1]);
                let dd = dx * dx + dy * dy * ky * ky;
                if dd < b1 {
                    b2 = b1;
                    b1 = dd;
                    best.id = id;
                    best.d = [dx, dy];
                } else if dd < b2 {
                    b2 = dd;
                }
            }
        }
        best.f1 = b1.sqrt();
        best.f2 = b2.sqrt();
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
