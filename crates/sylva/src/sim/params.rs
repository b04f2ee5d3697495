//! The simulation's options: which wind model runs ([`WindModel`]), the step,
//! the wind and gravity both models share, the assignment's factors (`tp3`),
//! and the physical model's wind, scale and material constants ([`Physics`]),
//! each with its documented default and checked range.

use super::model::SimError;

/// Which model moves the tree.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum WindModel {
    /// The assignment's model (TP3): restitution `stiffness * a0 * phi^2`,
    /// the wind `(u(t), 0, v(t)) / sqrt(mass)`, velocity damping per step.
    Tp3,
    /// Beam physics in SI units: wooden segments with mass, bending
    /// stiffness and damping, gravity, aerodynamic drag in a gusty wind field
    /// (see [`super::physical`]).
    #[default]
    Physical,
}

impl WindModel {
    /// Every model, in the order a picker lists them.
    pub const ALL: [WindModel; 2] = [WindModel::Tp3, WindModel::Physical];

    /// The model's name on the command line and in files: `tp3` or `physical`.
    pub fn name(self) -> &'static str {
        match self {
            WindModel::Tp3 => "tp3",
            WindModel::Physical => "physical",
        }
    }

    /// The model called `name` (as [`WindModel::name`] writes it).
    pub fn parse(name: &str) -> Option<WindModel> {
        WindModel::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// Material, air and wind-field constants of the physical model, in SI units.
/// [`Physics::default`] is a broad-leaved hardwood in open terrain; each
/// field says where its value comes from.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[non_exhaustive]
pub struct Physics {
    /// Young's modulus of the wood along the grain, Pa (default 10 GPa: green
    /// hardwoods in the USDA Wood Handbook, FPL-GTR-190 (2010), table 5-3a,
    /// e.g. red oak 9.3, white ash 9.9, sugar maple 10.7 GPa).
    pub youngs_modulus: f64,
    /// Density of the wood, kg/m³ (default 700: broad-leaved hardwoods such
    /// as oak, ash and maple at 12 % moisture, Wood Handbook chapter 4).
    pub wood_density: f64,
    /// Damping ratio of every joint against its own subtree's inertia
    /// (default 0.05: measured sway damping ratios of trees run from a few
    /// per cent to over 10 %, Moore & Maguire, Trees 18 (2004) 195-203; the
    /// aerodynamic part comes from the drag, so the joints take 5 %).
    pub damping_ratio: f64,
    /// Density of the air, kg/m³ (default 1.225: the ISA at sea level, 15 °C).
    pub air_density: f64,
    /// Drag coefficient of a branch in cross-flow (default 1.2: a circular
    /// cylinder at Reynolds numbers 1e4 to 2e5, Hoerner, Fluid-Dynamic Drag
    /// (1965), chapter 3); drag acts on the velocity normal to the branch.
    pub branch_drag: f64,
    /// Drag coefficient of the crown's foliage on the crown's frontal area
    /// (the leaves shelter each other, so a crown is measured whole; default
    /// 0.3: wind-tunnel crowns of three hardwoods measure 0.15 to 0.22 at
    /// 20 m/s, more at lower speeds as they streamline less, Vollsinger et
    /// al., Can. J. For. Res. 35 (2005) 1238-1249). The crown's drag is shared
    /// out over the leafy branches by length.
    pub crown_drag: f64,
    /// Leaf area index of the crown: leaf area over the crown's projected
    /// area, spread evenly over the leafy branches' length (default 4:
    /// temperate broad-leaved stands measure 3 to 6, Bréda, J. Exp. Bot. 54
    /// (2003) 2403-2417).
    pub leaf_area_index: f64,
    /// Fresh leaf mass per leaf area, kg/m² (default 0.2: a dry mass per area
    /// of about 75 g/m² for deciduous woody species, Poorter et al., New
    /// Phytologist 182 (2009) 565-588, with about 60 % water).
    pub leaf_mass_per_area: f64,
    /// Radius of a shoot at a branch tip, m: with the pipe model, the least
    /// a branch's wood is (default 2 mm: an estimate, the current-year
    /// shoots of broad-leaved trees are a few millimetres thick).
    pub shoot_radius: f64,
    /// Branches with a base radius under this fraction of the root's carry
    /// leaves (default 0.1: where the meshes draw leaves by default).
    pub leaf_cutoff: f64,
    /// Turbulence intensity: the gusts' standard deviation along the wind
    /// over the mean speed (default 0.2: `1 / ln(z / z0)` of Eurocode 1
    /// (EN 1991-1-4) at 10 m over terrain of roughness length 0.07 m).
    pub turbulence_intensity: f64,
    /// Integral length scale of the gusts along the wind, m (default 60: the
    /// Eurocode 1 formula `300 (z / 200)^(0.67 + 0.05 ln z0)` at 10 m).
    pub gust_length_scale: f64,
    /// Exponent of the power law of the mean wind over height (default 1/7:
    /// open terrain); the mean speed is `wind_speed` at `reference_height`.
    pub shear_exponent: f64,
    /// Height at which `wind_speed` is the mean speed, m (default 10: the
    /// standard anemometer height of the WMO).
    pub reference_height: f64,
    /// The grown shape is the tree's shape under its own weight (default
    /// true: each joint holds its subtree's weight at rest, as a tree's
    /// reaction wood does); false: it is unloaded and sags, as a beam built
    /// straight does under its weight.
    pub grown_under_gravity: bool,
}

impl Default for Physics {
    fn default() -> Self {
        Physics::hardwood()
    }
}

impl Physics {
    /// A broad-leaved hardwood in open terrain (the documented defaults).
    pub fn hardwood() -> Physics {
        Physics {
            youngs_modulus: 10e9,
            wood_density: 700.0,
            damping_ratio: 0.05,
            air_density: 1.225,
            branch_drag: 1.2,
            crown_drag: 0.3,
            leaf_area_index: 4.0,
            leaf_mass_per_area: 0.2,
            shoot_radius: 0.002,
            leaf_cutoff: 0.1,
            turbulence_intensity: 0.2,
            gust_length_scale: 60.0,
            shear_exponent: 1.0 / 7.0,
            reference_height: 10.0,
            grown_under_gravity: true,
        }
    }

    /// Checks every constant's range.
    pub fn validate(&self) -> Result<(), SimError> {
        let positive = |v: f64, max: f64| v > 0.0 && v <= max;
        let within = |v: f64, max: f64| (0.0..=max).contains(&v);
        check(
            "youngs_modulus",
            self.youngs_modulus,
            positive(self.youngs_modulus, 1e13),
            "a modulus in (0, 1e13] Pa",
        )?;
        check(
            "wood_density",
            self.wood_density,
            positive(self.wood_density, 1e5),
            "a density in (0, 1e5] kg/m³",
        )?;
        check(
            "damping_ratio",
            self.damping_ratio,
            within(self.damping_ratio, 10.0),
            "a ratio in [0, 10]",
        )?;
        check(
            "air_density",
            self.air_density,
            within(self.air_density, 100.0),
            "a density in [0, 100] kg/m³",
        )?;
        check(
            "branch_drag",
            self.branch_drag,
            within(self.branch_drag, 10.0),
            "a drag coefficient in [0, 10]",
        )?;
        check(
            "crown_drag",
            self.crown_drag,
            within(self.crown_drag, 10.0),
            "a drag coefficient in [0, 10]",
        )?;
        check(
            "leaf_area_index",
            self.leaf_area_index,
            within(self.leaf_area_index, 100.0),
            "an index in [0, 100]",
        )?;
        check(
            "leaf_mass_per_area",
            self.leaf_mass_per_area,
            within(self.leaf_mass_per_area, 100.0),
            "a mass in [0, 100] kg/m²",
        )?;
        check(
            "shoot_radius",
            self.shoot_radius,
            within(self.shoot_radius, 1.0),
            "a radius in [0, 1] m",
        )?;
        check(
            "leaf_cutoff",
            self.leaf_cutoff,
            within(self.leaf_cutoff, 1e6),
            "a fraction of the root's radius in [0, 1e6]",
        )?;
        check(
            "turbulence_intensity",
            self.turbulence_intensity,
            within(self.turbulence_intensity, 1.0),
            "an intensity in [0, 1]",
        )?;
        check(
            "gust_length_scale",
            self.gust_length_scale,
            (1e-3..=1e5).contains(&self.gust_length_scale),
            "a length in [0.001, 1e5] m",
        )?;
        check(
            "shear_exponent",
            self.shear_exponent,
            within(self.shear_exponent, 1.0),
            "an exponent in [0, 1]",
        )?;
        check(
            "reference_height",
            self.reference_height,
            (1e-3..=1e4).contains(&self.reference_height),
            "a height in [0.001, 1e4] m",
        )?;
        Ok(())
    }
}

/// The simulation's parameters. [`SimParams::tp3`] is the assignment's model
/// with its figures; [`SimParams::physical`] (also [`Default`]) the physical
/// one. Each model reads the fields it names and ignores the others, so one
/// value can switch models by its `model` field alone.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[non_exhaustive]
pub struct SimParams {
    /// Which model runs (default [`WindModel::Physical`]).
    pub model: WindModel,
    /// Step of simulated time, seconds (default 0.01; the physical model is
    /// stable up to at least 1/30).
    pub dt: f64,
    /// `tp3`: velocity factor kept after each step, in `[0, 1]` (default 0.7).
    pub damping: f64,
    /// `tp3`: restitution factor, a bend of `phi` adds `stiffness * a0 * phi^2` (default 1000).
    pub stiffness: f64,
    /// `tp3`: factor on the wind's strength (default 1; 0 turns the wind off).
    pub wind_scale: f64,
    /// Turn of the wind about +Y, radians (default 0: `tp3`'s `(u, 0, v)`;
    /// the physical model's mean wind blows along +X turned by this angle).
    pub wind_direction: f64,
    /// Factor on gravity (default 1; 0 turns it off).
    pub gravity_scale: f64,
    /// `physical`: mean wind speed at the reference height, m/s (default 10).
    pub wind_speed: f64,
    /// `physical`: gusts on (default) or a steady mean wind.
    pub gusts: bool,
    /// `physical`: seed of the gusts' phases and directions (default 0).
    pub seed: u64,
    /// `physical`: the tree's size in metres, the largest extent of its rest
    /// skeleton's bounding box (an upright tree's height); it sets the scale
    /// from model units to metres (default 10: SmallTree as a 10 m tree).
    pub tree_size: f64,
    /// `physical`: where the tree stands in the wind field, model units (a
    /// scene's tree offset), so neighbouring trees meet different gusts.
    pub placement: [f64; 3],
    /// `physical`: the wood, the air and the gusts.
    pub physics: Physics,
}

impl Default for SimParams {
    /// The physical model with its documented defaults.
    fn default() -> Self {
        SimParams::physical()
    }
}

/// Largest step of simulated time accepted, seconds.
pub const MAX_DT: f64 = 1.0;
/// Largest `|wind_scale|`, `|gravity_scale|` and `stiffness` accepted.
pub const MAX_FACTOR: f64 = 1e6;
/// Largest mean wind speed accepted, m/s (above any measured surface wind).
pub const MAX_WIND_SPEED: f64 = 120.0;
/// Largest tree size accepted, metres.
pub const MAX_TREE_SIZE: f64 = 1000.0;

/// `Ok` when `value` is finite and `ok`, else the named parameter's error.
fn check(name: &'static str, value: f64, ok: bool, expected: &'static str) -> Result<(), SimError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(SimError::Parameter {
            name,
            value,
            expected,
        })
    }
}

impl SimParams {
    /// The assignment's model with its parameters (every figure of the
    /// assignment's scenes D1 and D2).
    pub fn tp3() -> SimParams {
        SimParams {
            model: WindModel::Tp3,
            ..SimParams::physical()
        }
    }

    /// The physical model with its documented defaults: a 10 m broad-leaved
    /// tree in a gusty 10 m/s wind.
    pub fn physical() -> SimParams {
        SimParams {
            model: WindModel::Physical,
            dt: 0.01,
            damping: 0.7,
            stiffness: 1000.0,
            wind_scale: 1.0,
            wind_direction: 0.0,
            gravity_scale: 1.0,
            wind_speed: 10.0,
            gusts: true,
            seed: 0,
            tree_size: 10.0,
            placement: [0.0; 3],
            physics: Physics::hardwood(),
        }
    }

    /// These parameters with `model` in force.
    pub fn with_model(self, model: WindModel) -> SimParams {
        SimParams { model, ..self }
    }

    /// Checks every parameter's range (of both models, so switching models
    /// never meets an unchecked value).
    pub fn validate(&self) -> Result<(), SimError> {
        check(
            "dt",
            self.dt,
            self.dt > 0.0 && self.dt <= MAX_DT,
            "a step in (0, 1] seconds",
        )?;
        check(
            "damping",
            self.damping,
            (0.0..=1.0).contains(&self.damping),
            "a factor in [0, 1]",
        )?;
        check(
            "stiffness",
            self.stiffness,
            (0.0..=MAX_FACTOR).contains(&self.stiffness),
            "a factor in [0, 1e6]",
        )?;
        check(
            "wind_scale",
            self.wind_scale,
            self.wind_scale.abs() <= MAX_FACTOR,
            "a factor in [-1e6, 1e6]",
        )?;
        check(
            "wind_direction",
            self.wind_direction,
            true,
            "a finite angle in radians",
        )?;
        check(
            "gravity_scale",
            self.gravity_scale,
            self.gravity_scale.abs() <= MAX_FACTOR,
            "a factor in [-1e6, 1e6]",
        )?;
        check(
            "wind_speed",
            self.wind_speed,
            (0.0..=MAX_WIND_SPEED).contains(&self.wind_speed),
            "a speed in [0, 120] m/s",
        )?;
        check(
            "tree_size",
            self.tree_size,
            self.tree_size >= 1e-3 && self.tree_size <= MAX_TREE_SIZE,
            "a size in [0.001, 1000] metres",
        )?;
        for v in self.placement {
            check(
                "placement",
                v,
                v.abs() <= 1e9,
                "finite coordinates within 1e9 model units",
            )?;
        }
        self.physics.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constructors_pick_the_model_and_share_the_rest() {
        assert_eq!(SimParams::default(), SimParams::physical());
        assert_eq!(SimParams::tp3().model, WindModel::Tp3);
        assert_eq!(
            SimParams::tp3().with_model(WindModel::Physical),
            SimParams::physical()
        );
        for m in WindModel::ALL {
            assert_eq!(WindModel::parse(m.name()), Some(m));
        }
        assert_eq!(WindModel::parse("TP3"), None);
        SimParams::physical().validate().unwrap();
        SimParams::tp3().validate().unwrap();
    }

    #[test]
    fn physical_parameters_are_checked_by_name() {
        let ok = SimParams::physical();
        let mut cases: Vec<(&str, SimParams)> = Vec::new();
        let mut with = |name, f: &dyn Fn(&mut SimParams)| {
            let mut p = ok;
            f(&mut p);
            cases.push((name, p));
        };
        with("wind_speed", &|p| p.wind_speed = -1.0);
        with("wind_speed", &|p| p.wind_speed = 500.0);
        with("tree_size", &|p| p.tree_size = 0.0);
        with("tree_size", &|p| p.tree_size = f64::NAN);
        with("placement", &|p| p.placement[1] = f64::INFINITY);
        with("youngs_modulus", &|p| p.physics.youngs_modulus = 0.0);
        with("wood_density", &|p| p.physics.wood_density = -700.0);
        with("damping_ratio", &|p| p.physics.damping_ratio = 11.0);
        with("air_density", &|p| p.physics.air_density = f64::NAN);
        with("branch_drag", &|p| p.physics.branch_drag = -0.1);
        with("crown_drag", &|p| p.physics.crown_drag = 20.0);
        with("leaf_area_index", &|p| p.physics.leaf_area_index = -1.0);
        with("leaf_mass_per_area", &|p| {
            p.physics.leaf_mass_per_area = 1e3
        });
        with("leaf_cutoff", &|p| p.physics.leaf_cutoff = -1.0);
        with("shoot_radius", &|p| p.physics.shoot_radius = 2.0);
        with("turbulence_intensity", &|p| {
            p.physics.turbulence_intensity = 2.0
        });
        with("gust_length_scale", &|p| p.physics.gust_length_scale = 0.0);
        with("shear_exponent", &|p| p.physics.shear_exponent = -0.5);
        with("reference_height", &|p| p.physics.reference_height = 0.0);
        for (name, p) in cases {
            match p.validate() {
                Err(SimError::Parameter { name: n, .. }) => assert_eq!(n, name),
                other => panic!("{name}: {other:?}"),
            }
            // Checked whichever model is in force.
            assert!(p.with_model(WindModel::Tp3).validate().is_err(), "{name}");
        }
    }
}
