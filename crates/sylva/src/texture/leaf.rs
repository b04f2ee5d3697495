//! Leaf atlases: a grid of leaf variants jittered from the seed, each drawn
//! analytically (a silhouette as a half-width along the midrib, a petiole,
//! a midrib, secondary veins and a faint vein net; or a fascicle of needles)
//! with a one-pixel antialiased alpha edge.

use super::noise::{floor, mix, scale, smoothstep, to_rgba8, Fbm, Grid, Worley};
use super::{validate_size, Image, LeafAtlas, LeafForm};
use crate::rng::Pcg32;
use rayon::prelude::*;

/// Cells across and down in every atlas.
const GRID: u32 = super::LEAF_ATLAS_GRID;

/// The leaf atlas of `form`, `size x size` pixels, a 2 x 2 grid of variants
/// made from `seed`, laid out as the module's docs say.
///
/// Panics unless `size` passes [`validate_size`].
pub fn leaf_atlas(form: LeafForm, size: u32, seed: u64) -> LeafAtlas {
    if let Err(e) = validate_size("leaf_size", size) {
        panic!("{e}");
    }
    let variants: Vec<Variant> = (0..GRID * GRID)
        .map(|k| {
            let mut rng = Pcg32::new(seed, 400 + k as u64);
            match form {
                LeafForm::Ovate => Variant::Blade(Blade::ovate(&mut rng)),
                LeafForm::Lobed => Variant::Blade(Blade::lobed(&mut rng)),
                LeafForm::Needles => Variant::Fascicle(Fascicle::new(&mut rng)),
            }
        })
        .collect();
    let tint = Grid::of(&Fbm::new(4, 4, 3, seed, 501), size);
    let net = Worley::new(64, 64, 0.9, seed, 502);
    let n = size as usize;
    let cell = (size / GRID) as usize;
    let cs = cell as f32;
    let inv = 1.0 / size as f32;
    let mut pixels = vec![[0u8; 4]; n * n];
    let pixel = 1.0 / cs;
    pixels.par_chunks_mut(n).enumerate().for_each(|(y, row)| {
        let cy = y % cell;
        // Cell coordinates: x right from the centre line, y up from the base.
        let py = 1.0 - (cy as f32 + 0.5) * pixel;
        let v = (y as f32 + 0.5) * inv;
        let first = (y / cell) * GRID as usize;
        for (c, cells) in row.chunks_mut(cell).enumerate() {
            let variant = &variants[first + c];
            for (i, p) in cells.iter_mut().enumerate() {
                let at = Texel {
                    px: (i as f32 + 0.5) * pixel - 0.5,
                    py,
                    u: ((c * cell + i) as f32 + 0.5) * inv,
                    v,
                    pixel,
                };
                let (d, col) = match variant {
                    Variant::Blade(b) => b.shade(&at, &tint, &net),
                    Variant::Fascicle(f) => f.shade(&at, &tint),
                };
                // d: signed distance to the silhouette in cell units, < 0 inside.
                *p = to_rgba8(col, 0.5 - d * cs);
            }
        }
    });
    LeafAtlas {
        image: Image {
            width: size,
            height: size,
            pixels,
        },
        cols: GRID,
        rows: GRID,
    }
}

/// One pixel: its cell coordinates, its atlas coordinates and a pixel's
/// size in cell units.
struct Texel {
    px: f32,
    py: f32,
    u: f32,
    v: f32,
    pixel: f32,
}

enum Variant {
    Blade(Blade),
    Fascicle(Fascicle),
}

/// How a blade's margin departs from its smooth outline.
enum Margin {
    /// Forward-pointing teeth, `count` along the blade, `depth` of the width.
    Toothed { count: f32, depth: f32 },
    /// `count` rounded lobes a side, sinuses cut `depth` of the width.
    Lobed { count: f32, depth: f32 },
}

/// A flat leaf: petiole, then a blade whose half-width follows
/// `s^a (1 - s)^b` along the midrib (`s` 0 at the blade's base, 1 at the tip).
struct Blade {
    petiole: f32,
    tip: f32,
    width: f32,
    a: f32,
    b: f32,
    peak: f32,
    bend: f32,
    margin: Margin,
    /// Phase of the margin and of the veins on each side (left, right).
    phase: [f32; 2],
    /// How far the margin's features point forward: a point `x` out from
    /// the midrib takes the outline of `s - shear * x`.
    shear: f32,
    veins: f32,
    vein_slope: f32,
    green: [f32; 3],
    light: [f32; 3],
    /// [`Blade::half_width`] tabulated over `s` in [0, 1], per side.
    profile: [Vec<f32>; 2],
}

/// Samples of a blade's tabulated half-width.
const PROFILE: usize = 1024;

impl Blade {
    /// This blade with its half-width tabulated.
    fn tabulated(mut self) -> Blade {
        self.profile = [0, 1].map(|side| {
            (0..=PROFILE)
                .map(|i| self.half_width(i as f32 / PROFILE as f32, side))
                .collect()
        });
        self
    }

    /// The tabulated half-width at `s` on `side`, linearly interpolated.
    fn width_at(&self, s: f32, side: usize) -> f32 {
        if s <= 0.0 || s >= 1.0 {
            return 0.0;
        }
        let x = s * PROFILE as f32;
        let i = x as usize;
        let t = &self.profile[side];
        t[i] + (t[i + 1] - t[i]) * (x - i as f32)
    }

    fn outline(
        petiole: f32,
        tip: f32,
        width: f32,
        a: f32,
        b: f32,
    ) -> (f32, f32, f32, f32, f32, f32) {
        let m = a / (a + b);
        let peak = m.powf(a) * (1.0 - m).powf(b);
        (petiole, tip, width, a, b, peak)
    }

    /// Beech-like: egg-shaped, widest below the middle, finely toothed.
    fn ovate(rng: &mut Pcg32) -> Blade {
        let (petiole, tip, width, a, b, peak) = Blade::outline(
            rng.range_f32(0.08, 0.12),
            rng.range_f32(0.93, 0.97),
            rng.range_f32(0.27, 0.33),
            rng.range_f32(0.55, 0.8),
            rng.range_f32(0.95, 1.15),
        );
        let t = rng.next_f32();
        Blade {
            petiole,
            tip,
            width,
            a,
            b,
            peak,
            bend: rng.range_f32(-0.04, 0.04),
            margin: Margin::Toothed {
                count: rng.range_f32(16.0, 24.0),
                depth: 0.035,
            },
            phase: [rng.next_f32(), rng.next_f32()],
            shear: 0.0,
            veins: rng.range_f32(7.0, 9.5),
            vein_slope: rng.range_f32(0.35, 0.5),
            green: mix([0.18, 0.34, 0.08], [0.27, 0.44, 0.12], t),
            light: [0.52, 0.62, 0.28],
            profile: Default::default(),
        }
        .tabulated()
    }

    /// Oak-like: narrow base, widest above the middle, rounded lobes.
    fn lobed(rng: &mut Pcg32) -> Blade {
        let (petiole, tip, width, a, b, peak) = Blade::outline(
            rng.range_f32(0.05, 0.08),
            rng.range_f32(0.93, 0.97),
            rng.range_f32(0.32, 0.37),
            rng.range_f32(1.0, 1.3),
            rng.range_f32(0.45, 0.6),
        );
        let count = [3.5, 4.0, 4.5][(rng.next_u32() % 3) as usize];
        let left = rng.range_f32(0.0, 0.2);
        let t = rng.next_f32();
        Blade {
            petiole,
            tip,
            width,
            a,
            b,
            peak,
            bend: rng.range_f32(-0.03, 0.03),
            margin: Margin::Lobed {
                count,
                depth: rng.range_f32(0.6, 0.72),
            },
            phase: [left, left + rng.range_f32(0.25, 0.45)],
            shear: 0.3,
            veins: count,
            // Along the line of the lobes' tips (see `shade`).
            vein_slope: 0.3 * width,
            green: mix([0.15, 0.29, 0.08], [0.23, 0.38, 0.10], t),
            light: [0.50, 0.58, 0.27],
            profile: Default::default(),
        }
        .tabulated()
    }

    /// Half-width of the blade at `s` on side `side` (0 left, 1 right).
    fn half_width(&self, s: f32, side: usize) -> f32 {
        if s <= 0.0 || s >= 1.0 {
            return 0.0;
        }
        let env = self.width * s.powf(self.a) * (1.0 - s).powf(self.b) / self.peak;
        match self.margin {
            Margin::Toothed { count, depth } => {
                let t = (count * s + self.phase[side]).fract();
                env * (1.0 - depth * t)
            }
            Margin::Lobed { count, depth } => {
                let g = 0.5 - 0.5 * (std::f32::consts::TAU * (count * s + self.phase[side])).cos();
                // Shallower sinuses near the base and the tip.
                let fade = smoothstep(0.0, 0.2, s) * (1.0 - smoothstep(0.85, 1.0, s));
                env * (1.0 - depth * fade * g * g.sqrt())
            }
        }
    }

    /// Signed distance (cell units) and colour at `at`.
    fn shade(&self, at: &Texel, tint: &Grid, net: &Worley) -> (f32, [f32; 3]) {
        let len = self.tip - self.petiole;
        let s = (at.py - self.petiole) / len;
        let mid = self.bend * s.max(0.0) * s.max(0.0);
        let x = at.px - mid;
        let side = usize::from(x > 0.0);
        let ax = x.abs();
        // The petiole: a stalk from below the cell's bottom edge into the blade.
        let stalk = 0.013 - 0.005 * (at.py / self.petiole).clamp(0.0, 1.0);
        let d_stalk = if at.py < self.petiole + 0.02 {
            at.px.abs() - stalk
        } else {
            f32::MAX
        };
        let w = self.width_at(s - self.shear * ax, side);
        let d_blade = if w > 0.0 { ax - w } else { f32::MAX };
        let d = d_stalk.min(d_blade);
        if d > 3.0 * at.pixel {
            return (d.min(1.0), self.green);
        }
        let n = tint.at(at.u, at.v);
        let mut col = scale(
            mix(self.green, [0.36, 0.42, 0.10], 0.25 + 0.25 * n),
            0.95 + 0.15 * n,
        );
        if d_blade <= d_stalk {
            // Lighter near the margin.
            col = mix(
                col,
                self.light,
                0.25 * (1.0 - smoothstep(0.0, 0.03, -d_blade)),
            );
            let c = net.at(at.u, at.v, 1.0);
            col = scale(col, 0.93 + 0.1 * smoothstep(0.0, 0.08, c.f2 - c.f1));
            // Secondary veins, rising outward from the midrib.
            let rise = self.vein_slope * len / self.width;
            let f = (s - self.vein_slope * ax / self.width) * self.veins
                + self.phase[side]
                + self.vein_slope * self.veins * 0.85;
            let gap =
                (f - floor(f + 0.5) as f32).abs() / self.veins * len / (1.0 + rise * rise).sqrt();
            let vw = 0.0035 * (1.0 - ax / w.max(1e-3)).max(0.0) + 0.001;
            let vein = 1.0 - smoothstep(vw, vw + at.pixel, gap);
            col = mix(col, self.light, 0.55 * vein * smoothstep(0.0, 0.02, s));
        }
        // The midrib, tapering toward the tip, and the petiole.
        let rib = if s < 0.0 {
            stalk
        } else {
            0.009 * (1.0 - 0.8 * s.min(1.0))
        };
        let on_rib = 1.0 - smoothstep(rib, rib + at.pixel, if s < 0.0 { at.px.abs() } else { ax });
        col = mix(col, self.light, 0.75 * on_rib);
        (d, col)
    }
}

/// A fascicle: a brown sheath at the base and needles fanning out from it.
struct Fascicle {
    /// Per needle: the sine and cosine of its angle from vertical, length,
    /// bend, half-width.
    needles: Vec<[f32; 5]>,
    green: [f32; 3],
}

/// The sheath's height (cell units); the needles start at its top.
const SHEATH: f32 = 0.06;

impl Fascicle {
    fn new(rng: &mut Pcg32) -> Fascicle {
        // Odd, so that one needle stands on the centre line.
        let count = 5 + 2 * (rng.next_u32() % 2) as usize;
        let spread = rng.range_f32(0.22, 0.32);
        let needles = (0..count)
            .map(|i| {
                // The middle needle stands straight up; the others fan out.
                let t = i as f32 / (count - 1) as f32 * 2.0 - 1.0;
                let straight = 2 * i + 1 == count;
                let angle = if straight {
                    0.0
                } else {
                    spread * t + rng.range_f32(-0.04, 0.04)
                };
                let length = rng.range_f32(0.80, 0.90) * (1.0 - 0.1 * t.abs());
                let bend = if straight {
                    0.0
                } else {
                    t.signum() * rng.range_f32(0.0, 0.06)
                };
                let (sin, cos) = angle.sin_cos();
                [sin, cos, length, bend, rng.range_f32(0.009, 0.012)]
            })
            .collect();
        let t = rng.next_f32();
        Fascicle {
            needles,
            green: mix([0.12, 0.26, 0.10], [0.20, 0.35, 0.14], t),
        }
    }

    /// Signed distance (cell units) and colour at `at`.
    fn shade(&self, at: &Texel, tint: &Grid) -> (f32, [f32; 3]) {
        let sheath_w = 0.02 - 0.006 * (at.py / SHEATH).clamp(0.0, 1.0);
        let d_sheath = if at.py < SHEATH + 0.01 {
            at.px.abs() - sheath_w
        } else {
            f32::MAX
        };
        let (mut best, mut across, mut along) = (f32::MAX, 0.0, 0.0);
        let (qx, qy) = (at.px, at.py - SHEATH * 0.7);
        for &[sin, cos, length, bend, width] in &self.needles {
            let t = (qx * sin + qy * cos) / length;
            if !(-0.05..=1.0).contains(&t) {
                continue;
            }
            let lateral = qx * cos - qy * sin - bend * t * t * length;
            let half = width * (1.0 - t.max(0.0).powi(4)).sqrt();
            let d = lateral.abs() - half;
            if d < best {
                best = d;
                across = (lateral / half.max(1e-4)).clamp(-1.0, 1.0);
                along = t;
            }
        }
        let n = tint.at(at.u, at.v);
        if d_sheath < best {
            let col = mix(
                [0.30, 0.21, 0.13],
                [0.45, 0.35, 0.22],
                (at.py / SHEATH).clamp(0.0, 1.0),
            );
            return (d_sheath, col);
        }
        // A rounded needle: darker at its sides, a pale band along the middle,
        // browner at the tip.
        let round = (1.0 - across * across).sqrt();
        let mut col = scale(self.green, (0.65 + 0.45 * round) * (0.95 + 0.1 * n));
        col = mix(
            col,
            [0.40, 0.52, 0.36],
            0.3 * (1.0 - smoothstep(0.1, 0.35, across.abs())),
        );
        col = mix(col, [0.45, 0.38, 0.20], 0.6 * smoothstep(0.9, 1.0, along));
        (best.min(1.0), col)
    }
}
