//! The physical model's wind field: a mean wind along the wind direction
//! growing with height by a power law, plus seeded gusts, a sum of
//! [`MODES`] travelling cosine modes whose amplitudes follow the von Kármán
//! spectrum. Each mode moves downwind at the mean speed (Taylor's frozen
//! turbulence) and its fronts lie oblique to the wind, so the gusts vary in
//! time and, coherently, in space: neighbouring branches and trees meet them
//! at different times. The field is evaluated once per step on a
//! [`LATTICE`]³ lattice over the tree and interpolated trilinearly at each
//! branch's rest midpoint (gust structure finer than a third of the tree is
//! smoothed away).

use crate::rng::Pcg32;
use glam::DVec3;
use std::f64::consts::TAU;

/// Number of gust modes.
pub(in crate::sim) const MODES: usize = 16;
/// Lattice points per axis.
pub(in crate::sim) const LATTICE: usize = 4;
/// Lowest and highest reduced frequency `f L / U` of the modes.
const REDUCED_FREQUENCY: (f64, f64) = (0.02, 20.0);
/// Standard deviations across and up the wind relative to along it.
const LATERAL_RATIO: f64 = 0.75;
const VERTICAL_RATIO: f64 = 0.5;
/// Lowest height the mean-wind power law is evaluated at, metres.
const MIN_HEIGHT: f64 = 1.0;

/// The wind's inputs, in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(in crate::sim) struct WindSpec {
    /// Mean speed at the reference height, m/s.
    pub(in crate::sim) speed: f64,
    /// Turn of the mean wind (+X) about +Y, radians.
    pub(in crate::sim) direction: f64,
    /// Gusts on.
    pub(in crate::sim) gusts: bool,
    /// Seed of the modes.
    pub(in crate::sim) seed: u64,
    /// Along-wind turbulence intensity.
    pub(in crate::sim) intensity: f64,
    /// Integral length scale, m.
    pub(in crate::sim) length_scale: f64,
    /// Power-law exponent of the mean wind over height.
    pub(in crate::sim) shear: f64,
    /// Height of `speed`, m.
    pub(in crate::sim) reference_height: f64,
}

/// One travelling mode: `amplitude * cos(k . x - omega t + phase)`.
#[derive(Clone, Copy, Debug)]
struct Mode {
    amplitude: DVec3,
    omega: f64,
}

/// The field sampled on a lattice, updated each step.
#[derive(Clone, Debug)]
pub(in crate::sim) struct WindField {
    spec: WindSpec,
    /// Lattice origin and spacing, metres (world, with the tree's placement).
    origin: DVec3,
    spacing: DVec3,
    /// Height of the ground (the tree's foot), metres.
    ground: f64,
    modes: Vec<Mode>,
    /// Per mode, per lattice point: `(cos, sin)` of `k . x + phase`.
    phasors: Vec<(f64, f64)>,
    /// The mean wind at each lattice point.
    mean: Vec<DVec3>,
    /// The wind at each lattice point now, m/s.
    values: Vec<DVec3>,
}

/// The von Kármán spectrum of the along-wind gusts, `S(f)` in (m/s)² per Hz.
fn von_karman(f: f64, sigma: f64, length: f64, speed: f64) -> f64 {
    let n = f * length / speed;
    4.0 * sigma * sigma * (length / speed) / (1.0 + 70.8 * n * n).powf(5.0 / 6.0)
}

/// `S` integrated over `[a, b]` by Simpson's rule on a log scale.
fn band_variance(a: f64, b: f64, sigma: f64, length: f64, speed: f64) -> f64 {
    const N: usize = 16;
    let (la, lb) = (a.ln(), b.ln());
    let h = (lb - la) / N as f64;
    let g = |x: f64| {
        let f = x.exp();
        von_karman(f, sigma, length, speed) * f // d f = f d(ln f)
    };
    let mut sum = g(la) + g(lb);
    for i in 1..N {
        sum += g(la + h * i as f64) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    sum * h / 3.0
}

impl WindField {
    /// The field for a tree whose rest midpoints lie in `lo..hi` (metres,
    /// world, placement included), standing on `ground`.
    pub(in crate::sim) fn new(spec: WindSpec, lo: DVec3, hi: DVec3, ground: f64) -> WindField {
        let extent = (hi - lo).max(DVec3::splat(1e-6));
        let mut f = WindField {
            spec,
            origin: lo,
            spacing: extent / (LATTICE - 1) as f64,
            ground,
            modes: Vec::new(),
            phasors: Vec::new(),
            mean: Vec::new(),
            values: vec![DVec3::ZERO; LATTICE * LATTICE * LATTICE],
        };
        f.build();
        f
    }

    /// Lattice point `(i, j, k)`'s position, metres.
    fn point(&self, i: usize, j: usize, k: usize) -> DVec3 {
        self.origin + self.spacing * DVec3::new(i as f64, j as f64, k as f64)
    }

    fn build(&mut self) {
        let s = self.spec;
        let (sin, cos) = s.direction.sin_cos();
        // The mean wind's direction: +X turned about +Y (x, z) -> (c x + s z, -s x + c z).
        let along = DVec3::new(cos, 0.0, -sin);
        let across = DVec3::new(sin, 0.0, cos);
        let n = LATTICE;
        self.mean.clear();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let z = (self.point(i, j, k).y - self.ground).max(MIN_HEIGHT);
                    let profile = (z / s.reference_height).powf(s.shear);
                    self.mean.push(along * (s.speed * profile));
                }
            }
        }
        self.modes.clear();
        self.phasors.clear();
        let sigma = s.intensity * s.speed;
        if !s.gusts || sigma <= 0.0 {
            return;
        }
        let mut rng = Pcg32::seeded(s.seed ^ 0x005E_ED0F_6057);
        let mut uniform = || rng.next_f32() as f64;
        let speed = s.speed;
        let (lo, hi) = (
            REDUCED_FREQUENCY.0 * speed / s.length_scale,
            REDUCED_FREQUENCY.1 * speed / s.length_scale,
        );
        let ratio = (hi / lo).powf(1.0 / MODES as f64);
        for m in 0..MODES {
            let (a, b) = (lo * ratio.powi(m as i32), lo * ratio.powi(m as i32 + 1));
            let variance = band_variance(a, b, sigma, s.length_scale, speed);
            let f = a * (b / a).powf(uniform());
            // A random direction, weighted so the three components' variances
            // come out as 1 : 0.75² : 0.5² of the along-wind one on average.
            let dir = loop {
                let d = DVec3::new(uniform(), uniform(), uniform()) * 2.0 - 1.0;
                let l2 = d.length_squared();
                if l2 > 1e-4 && l2 <= 1.0 {
                    break d / l2.sqrt();
                }
            };
            let weights = DVec3::new(1.0, VERTICAL_RATIO, LATERAL_RATIO) * 3f64.sqrt();
            let local = dir * weights; // (along, up, across)
            let amplitude =
                (along * local.x + DVec3::Y * local.y + across * local.z) * (2.0 * variance).sqrt();
            let k_along = TAU * f / speed;
            let k = along * k_along
                + across * (k_along * 3.0 * (uniform() - 0.5))
                + DVec3::Y * (k_along * 1.5 * (uniform() - 0.5));
            let phase = TAU * uniform();
            self.modes.push(Mode {
                amplitude,
                omega: TAU * f,
            });
            for kz in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        let (sn, cs) = (k.dot(self.point(i, j, kz)) + phase).sin_cos();
                        self.phasors.push((cs, sn));
                    }
                }
            }
        }
    }

    /// Evaluates the field at simulated time `t` on the lattice.
    pub(in crate::sim) fn update(&mut self, t: f64) {
        self.values.copy_from_slice(&self.mean);
        let points = self.values.len();
        for (m, mode) in self.modes.iter().enumerate() {
            // cos(theta - omega t) = cos theta cos(omega t) + sin theta sin(omega t).
            let (st, ct) = (mode.omega * t).sin_cos();
            let ph = &self.phasors[m * points..(m + 1) * points];
            for (v, &(c, s)) in self.values.iter_mut().zip(ph) {
                *v += mode.amplitude * (c * ct + s * st);
            }
        }
    }

    /// Where a point `x` (metres, world) falls: its cell's first lattice
    /// index and the fractions within the cell.
    pub(in crate::sim) fn locate(&self, x: DVec3) -> (u32, [f32; 3]) {
        let g = ((x - self.origin) / self.spacing)
            .clamp(DVec3::ZERO, DVec3::splat((LATTICE - 1) as f64));
        let cell = g.floor().min(DVec3::splat((LATTICE - 2) as f64));
        let frac = g - cell;
        let (i, j, k) = (cell.x as usize, cell.y as usize, cell.z as usize);
        (
            (i + LATTICE * (j + LATTICE * k)) as u32,
            [frac.x as f32, frac.y as f32, frac.z as f32],
        )
    }

    /// The wind now at a located point (trilinear).
    #[inline]
    pub(in crate::sim) fn at(&self, cell: u32, frac: [f32; 3]) -> DVec3 {
        let c = cell as usize;
        let (fx, fy, fz) = (frac[0] as f64, frac[1] as f64, frac[2] as f64);
        let v = &self.values;
        let (sx, sy) = (LATTICE, LATTICE * LATTICE);
        let lerp = |a: DVec3, b: DVec3, t: f64| a + (b - a) * t;
        let x00 = lerp(v[c], v[c + 1], fx);
        let x10 = lerp(v[c + sx], v[c + sx + 1], fx);
        let x01 = lerp(v[c + sy], v[c + sy + 1], fx);
        let x11 = lerp(v[c + sx + sy], v[c + sx + sy + 1], fx);
        lerp(lerp(x00, x10, fy), lerp(x01, x11, fy), fz)
    }

    /// The mean wind (no gusts) at a point, m/s.
    #[cfg(test)]
    fn mean_at(&self, x: DVec3) -> DVec3 {
        let s = self.spec;
        let (sin, cos) = s.direction.sin_cos();
        let z = (x.y - self.ground).max(MIN_HEIGHT);
        DVec3::new(cos, 0.0, -sin) * (s.speed * (z / s.reference_height).powf(s.shear))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> WindSpec {
        WindSpec {
            speed: 10.0,
            direction: 0.0,
            gusts: true,
            seed: 1,
            intensity: 0.2,
            length_scale: 60.0,
            shear: 1.0 / 7.0,
            reference_height: 10.0,
        }
    }

    #[test]
    fn the_gusts_have_the_spectrums_variance_and_mean() {
        let mut f = WindField::new(spec(), DVec3::ZERO, DVec3::splat(10.0), 0.0);
        let (cell, frac) = f.locate(DVec3::new(5.0, 10.0, 5.0));
        // Averages over a long record at one point.
        let (mut sum, mut sum2, n) = (DVec3::ZERO, DVec3::ZERO, 200_000);
        for i in 0..n {
            f.update(i as f64 * 0.05);
            let w = f.at(cell, frac);
            sum += w;
            sum2 += w * w;
        }
        let mean = sum / n as f64;
        let sd = (sum2 / n as f64 - mean * mean).max(DVec3::ZERO);
        let sd = DVec3::new(sd.x.sqrt(), sd.y.sqrt(), sd.z.sqrt());
        assert!((mean.x - 10.0).abs() < 0.5, "mean {mean}");
        // The modes cover most of the spectrum: sigma_u = 0.2 * 10 = 2 m/s,
        // within the spread of 16 random directions.
        assert!(sd.x > 1.0 && sd.x < 3.0, "sd {sd}");
        assert!(sd.y > 0.2 && sd.z > 0.4 && sd.y < sd.x * 1.5, "sd {sd}");
    }

    #[test]
    fn gusts_vary_in_space_coherently_and_follow_the_seed() {
        let mut f = WindField::new(spec(), DVec3::ZERO, DVec3::splat(10.0), 0.0);
        let a = f.locate(DVec3::new(0.0, 5.0, 0.0));
        let b = f.locate(DVec3::new(0.3, 5.0, 0.0));
        let c = f.locate(DVec3::new(10.0, 5.0, 10.0));
        let (mut near, mut far) = (0f64, 0f64);
        for i in 0..2000 {
            f.update(i as f64 * 0.1);
            near = near.max((f.at(a.0, a.1) - f.at(b.0, b.1)).length());
            far = far.max((f.at(a.0, a.1) - f.at(c.0, c.1)).length());
        }
        assert!(far > 0.5 && near < far / 4.0, "near {near}, far {far}");
        let mut g = WindField::new(
            WindSpec { seed: 2, ..spec() },
            DVec3::ZERO,
            DVec3::splat(10.0),
            0.0,
        );
        f.update(3.0);
        g.update(3.0);
        assert!((f.at(a.0, a.1) - g.at(a.0, a.1)).length() > 1e-3);
    }

    #[test]
    fn steady_wind_follows_the_power_law_and_the_direction() {
        let s = WindSpec {
            gusts: false,
            direction: std::f64::consts::FRAC_PI_2,
            ..spec()
        };
        let mut f = WindField::new(s, DVec3::ZERO, DVec3::new(4.0, 20.0, 4.0), 0.0);
        f.update(7.0);
        let top = f.locate(DVec3::new(2.0, 20.0, 2.0));
        let w = f.at(top.0, top.1);
        let want = 10.0 * 2f64.powf(1.0 / 7.0);
        assert!((w - DVec3::new(0.0, 0.0, -want)).length() < 1e-9, "{w}");
        assert!((f.mean_at(DVec3::new(2.0, 20.0, 2.0)) - w).length() < 1e-9);
        let calm = WindField::new(
            WindSpec {
                speed: 0.0,
                ..spec()
            },
            DVec3::ZERO,
            DVec3::ONE,
            0.0,
        );
        assert!(calm.modes.is_empty());
    }
}
