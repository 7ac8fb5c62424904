//! `[units]`: the physical drop matched to the reduced one through its
//! dimensionless groups, and the derived reduced values written into the
//! scene (drop speed, gravity, viscosity, end time).

use super::checks::{err, positive, MAX_SPEED};
use crate::scene::init::drop_particle_count;
use crate::scene::schema::{Scene, Units};
use crate::scene::units::{self, Quantity, UnitMap};
use crate::scene::SceneError;

/// Resolve `[units]` (if given) into the scene.
pub(super) fn resolve(scene: &mut Scene, rho_liquid: f64) -> Result<Option<UnitMap>, SceneError> {
    match scene.units.clone() {
        Some(u) => {
            let map = match_units(scene, &u, rho_liquid)?;
            write_derived(scene, &u, &map)?;
            Ok(Some(map))
        }
        None => Ok(None),
    }
}

/// A derived value may be given in the scene only if it equals the derived one.
fn check_same(key: &str, given: Option<f64>, derived: f64) -> Result<(), SceneError> {
    match given {
        Some(v) if (v - derived).abs() > 1e-9 * derived.abs().max(1e-300) => Err(err(
            key,
            format!("is {v}, but [units] derives {derived:.12} from the dimensionless groups"),
            "leave it out when [units] is given (or give exactly the derived value)",
        )),
        _ => Ok(()),
    }
}

/// The unit map of `[units]`: its physical values matched to the first
/// drop, refused if a derived value is not finite or too fast.
fn match_units(scene: &Scene, u: &Units, rho_liquid: f64) -> Result<UnitMap, SceneError> {
    let (mut rho_p, mut gamma_p, mut nu_p) = units::liquid_properties(&u.liquid).ok_or_else(|| {
        err(
            "units.liquid",
            format!("'{}' is not a known liquid", u.liquid),
            "\"water\" (override its properties with units.density, units.surface_tension, units.kinematic_viscosity)",
        )
    })?;
    if let Some(s) = &u.density {
        rho_p = units::parse_quantity("units.density", s, Quantity::Density)?;
    }
    if let Some(s) = &u.surface_tension {
        gamma_p = units::parse_quantity("units.surface_tension", s, Quantity::SurfaceTension)?;
    }
    if let Some(s) = &u.kinematic_viscosity {
        nu_p = units::parse_quantity("units.kinematic_viscosity", s, Quantity::KinematicViscosity)?;
    }
    let g_p = match &u.gravity {
        Some(s) => units::parse_quantity("units.gravity", s, Quantity::Acceleration)?,
        None => 9.81,
    };
    let diameter_p = units::parse_quantity("units.diameter", &u.diameter, Quantity::Length)?;
    let speed_p = units::parse_quantity("units.speed", &u.speed, Quantity::Speed)?;
    let d = scene.dimension;
    let m = &scene.material;
    let gamma = match u.model_surface_tension {
        Some(g) => {
            positive("units.model_surface_tension", g)?;
            g
        }
        None => measured_surface_tension(d, scene)?,
    };
    // Reduced diameter of the first drop from its particle count and the liquid density.
    let n = drop_particle_count(d, &scene.drops[0]) as f64;
    let volume = n * m.mass / rho_liquid;
    let reduced_diameter = if d == 2 {
        2.0 * (volume / std::f64::consts::PI).sqrt()
    } else {
        2.0 * (3.0 * volume / (4.0 * std::f64::consts::PI)).cbrt()
    };
    let map = units::match_groups(
        diameter_p,
        speed_p,
        rho_p,
        gamma_p,
        nu_p,
        g_p,
        reduced_diameter,
        rho_liquid,
        gamma,
    );
    // Physical values at the ends of the f64 range can make a derived one
    // overflow or vanish (e.g. a speed of 1e300 m/s): refuse those.
    for (name, value) in [
        ("reduced speed", map.speed),
        ("reduced gravity", map.gravity),
        ("reduced kinematic viscosity", map.kinematic_viscosity),
        ("length unit", map.length),
        ("time unit", map.time),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(err(
                "units",
                format!(
                    "the derived {name} is {value:e} (We {:e}, Re {:e}, Bo {:e})",
                    map.weber, map.reynolds, map.bond
                ),
                "physical values whose dimensionless groups and reduced values are finite and positive",
            ));
        }
    }
    if map.speed > MAX_SPEED {
        return Err(err(
            "units.speed",
            format!("'{}' gives the reduced speed {:e}", u.speed, map.speed),
            &format!("a speed whose reduced value is at most {MAX_SPEED} (the liquid's sound speed is about 5)"),
        ));
    }
    Ok(map)
}

/// The model surface tension measured for this dimension and model variant
/// (kernel, particle mass, pair-noise temperature, T and h).
fn measured_surface_tension(d: usize, scene: &Scene) -> Result<f64, SceneError> {
    let m = &scene.material;
    let noise = scene.pair_noise.as_ref().map_or(0.0, |n| n.temperature);
    units::model_surface_tension(d, m.kernel, m.mass, noise, m.temperature, m.h)
        .map(|e| e.gamma)
        .ok_or_else(|| {
            let known: Vec<String> = units::surface_tension_table().iter().map(|e| e.describe()).collect();
            let noise_text = if noise > 0.0 {
                format!(", pair noise k T_n {noise}")
            } else {
                String::new()
            };
            err(
                "units.model_surface_tension",
                format!(
                    "no measured model surface tension for d {d}, {} kernel, m {}{noise_text}, T {}, h {}",
                    m.kernel.name(),
                    m.mass,
                    m.temperature,
                    m.h
                ),
                &format!(
                    "a scene at one of {} or an explicit units.model_surface_tension",
                    known.join(", ")
                ),
            )
        })
}

/// Write the derived values into the scene (so scene.toml is complete);
/// a value the scene also gives must equal the derived one.
fn write_derived(scene: &mut Scene, u: &Units, map: &UnitMap) -> Result<(), SceneError> {
    let d = scene.dimension;
    let mut velocity = vec![0.0; d];
    velocity[1] = -map.speed;
    if let Some(v) = &scene.drops[0].velocity {
        for (k, (&given, &derived)) in v.iter().zip(&velocity).enumerate() {
            check_same(&format!("drop.0.velocity[{k}]"), Some(given), derived)?;
        }
    }
    scene.drops[0].velocity = Some(velocity);
    if let Some(g) = &mut scene.gravity {
        check_same("gravity.g", g.g, map.gravity)?;
        g.g = Some(map.gravity);
    }
    if let Some(v) = &mut scene.viscosity {
        if v.shear.is_some() {
            return Err(err(
                "viscosity.shear",
                "is set, but [units] derives the viscosity from the Reynolds number".into(),
                "leave viscosity.shear out when [units] is given",
            ));
        }
        check_same("viscosity.kinematic", v.kinematic, map.kinematic_viscosity)?;
        v.kinematic = Some(map.kinematic_viscosity);
    }
    if let Some(end) = &u.end {
        let end_s = units::parse_quantity("units.end", end, Quantity::Time)?;
        let reduced_end = end_s / map.time;
        if !reduced_end.is_finite() {
            return Err(err(
                "units.end",
                format!("'{end}' is {reduced_end:e} reduced time units"),
                "a simulated time that is finite in reduced units",
            ));
        }
        if scene.run.steps.is_some() {
            return Err(err(
                "run.steps",
                "is set together with units.end".into(),
                "one of run.steps, run.end_time, units.end",
            ));
        }
        check_same("run.end_time", scene.run.end_time, reduced_end)?;
        scene.run.end_time = Some(reduced_end);
    }
    Ok(())
}
