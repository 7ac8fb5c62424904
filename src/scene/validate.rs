//! Scene validation: every check that can be made before any particle moves,
//! each failing with one `SceneError` line. Also resolves `[units]` into
//! reduced values, so that the resolved scene is self-contained.

use super::init::{drop_particle_count, lattice_density};
use super::schema::*;
use super::units::{self, Quantity, UnitMap};
use super::SceneError;
use crate::physics::eos::VdwEos;

/// A validated scene with its units resolved.
#[derive(Clone, Debug)]
pub struct Setup {
    pub scene: Scene,
    pub units: Option<UnitMap>,
    /// Density of the free liquid at T0 (zero pressure).
    pub rho_liquid: f64,
}

fn err(key: &str, message: String, allowed: &str) -> SceneError {
    SceneError::new(key, &message, allowed)
}

fn positive(key: &str, value: f64) -> Result<(), SceneError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(err(key, format!("{value} is not positive"), "a finite number > 0"))
    }
}

fn non_negative(key: &str, value: f64) -> Result<(), SceneError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(err(
            key,
            format!("{value} is negative or not finite"),
            "a finite number >= 0",
        ))
    }
}

fn vector(key: &str, values: &[f64], dimension: usize) -> Result<(), SceneError> {
    if values.len() != dimension {
        return Err(err(
            key,
            format!("has {} values", values.len()),
            &format!("{dimension} numbers (one per axis)"),
        ));
    }
    if values.iter().any(|v| !v.is_finite()) {
        return Err(err(key, "holds a value that is not finite".into(), "finite numbers"));
    }
    Ok(())
}

/// Coordinates (drop centres and gaps, the wall's extent, the domain box)
/// must lie within this many smoothing lengths h of the origin: beyond it
/// a lattice of spacing about h/3 loses its shape in f64 (at 1e15 the
/// spacing 0.8 rounds to multiples of 0.125; at 1e300 a drop collapses to a
/// line) and the neighbour grid's cell keys overflow.
pub const MAX_COORDINATE_IN_H: f64 = 1e5;

/// The largest speed a drop may start with (reduced units; the liquid's
/// sound speed is about 5 at T 0.4): beyond it the kinetic energy is
/// meaningless, and at 1e155 it overflows.
pub const MAX_SPEED: f64 = 1e3;

fn within_reach(key: &str, values: &[f64], h: f64) -> Result<(), SceneError> {
    let limit = MAX_COORDINATE_IN_H * h;
    match values.iter().find(|v| !(v.abs() <= limit)) {
        Some(v) => Err(err(
            key,
            format!("{v} is farther than {MAX_COORDINATE_IN_H:.0e} h = {limit:e} from the origin"),
            &format!(
                "coordinates within +-{limit:e} ({MAX_COORDINATE_IN_H:.0e} material.h: farther out the lattice loses precision and the cell grid overflows)"
            ),
        )),
        None => Ok(()),
    }
}

fn range_pair(key: &str, values: &[f64]) -> Result<(), SceneError> {
    if values.len() != 2 || !(values[0] < values[1]) || values.iter().any(|v| !v.is_finite()) {
        return Err(err(
            key,
            format!("{values:?} is not [min, max] with min < max"),
            "[min, max], finite, min < max",
        ));
    }
    Ok(())
}

/// The barrier check (`wall::wall_barrier`) may sum at most this many core
/// terms (a few seconds); the paper's wall sums 1.6e5 in 2D, 2.7e7 in 3D.
pub const MAX_BARRIER_TERMS: f64 = 1e9;

/// Particles of a drop as estimated from its size, before any is made
/// (in f64: a block's counts may overflow an integer product).
pub fn estimated_drop_particles(dimension: usize, drop: &Drop) -> f64 {
    match drop.shape {
        Shape::Block => drop
            .n
            .as_ref()
            .map(|n| n.iter().map(|&k| k as f64).product())
            .unwrap_or(0.0),
        Shape::Disk => {
            let cells = drop.diameter.unwrap_or(0.0) / drop.spacing;
            if dimension == 2 {
                std::f64::consts::FRAC_PI_4 * cells * cells
            } else {
                std::f64::consts::FRAC_PI_6 * cells * cells * cells
            }
        }
    }
}

/// Particles of a wall (as `wall::wall_particles` makes them, in f64).
pub fn estimated_wall_particles(dimension: usize, wall: &WallSection) -> f64 {
    let count = |r: &[f64]| ((r[1] - r[0]) / wall.spacing).floor() + 1.0;
    let nz = match (&wall.z, dimension) {
        (Some(z), 3) => count(z),
        _ => 1.0,
    };
    wall.rows as f64 * count(&wall.x) * nz
}

/// Core terms the barrier check sums: sample offsets x normal steps x the
/// wall patch (the loops of `wall::wall_barrier`, in f64).
pub fn barrier_terms(dimension: usize, wall: &WallSection) -> f64 {
    let s = wall.spacing;
    let columns = 2.0 * ((wall.range / s).ceil() + 2.0) + 1.0;
    let rows = wall.rows as f64;
    let patch = rows * if dimension == 3 { columns * columns } else { columns };
    let depth = 2.0 * wall.range + (rows - 1.0) * s * super::wall::ROW_GAP_FRACTION;
    let steps = (depth / 0.005).ceil() + 1.0;
    let samples = if dimension == 3 { 256.0 } else { 16.0 };
    samples * steps * patch
}

fn too_many(key: &str, what: &str, estimate: f64, limit: u64) -> SceneError {
    err(
        key,
        format!("{what} about {estimate:.3e} particles, more than run.max_particles = {limit}"),
        &format!(
            "at most {limit} particles in the scene (drops and wall; raise run.max_particles if so many are meant: every rank builds the whole initial state, about 200 bytes a particle)"
        ),
    )
}

/// The spacings whose lattice density lies between the liquid spinodal and
/// 0.99 of the pole: (smallest, largest) allowed spacing.
pub fn liquid_spacing_window(
    dimension: usize,
    eos: &VdwEos,
    temperature: f64,
    h: f64,
    mass: f64,
) -> Option<(f64, f64)> {
    let spinodal = eos.liquid_spinodal(temperature)?;
    let pole = 0.99 * eos.pole_density();
    let density = |s: f64| lattice_density(dimension, s, h, mass);
    // The lattice density falls monotonically with spacing in this range.
    let solve = |target: f64| {
        let (mut lo, mut hi) = (0.05 * h, h);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if density(mid) > target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    Some((solve(pole), solve(spinodal)))
}

/// Check the scene and resolve its units.
pub fn validate(mut scene: Scene) -> Result<Setup, SceneError> {
    let d = scene.dimension;
    if d != 2 && d != 3 {
        return Err(err("dimension", format!("{d} is not supported"), "2 or 3"));
    }
    // ---- output and run ----
    if scene.output.dir.trim().is_empty() {
        return Err(err("output.dir", "is empty".into(), "a directory path"));
    }
    if scene.output.snapshot_every == 0 {
        return Err(err("output.snapshot_every", "is 0".into(), "a whole number >= 1"));
    }
    if scene.output.diagnostics_every == 0 {
        return Err(err("output.diagnostics_every", "is 0".into(), "a whole number >= 1"));
    }
    if !(scene.run.density_limit > 0.0 && scene.run.density_limit < 1.0) {
        return Err(err(
            "run.density_limit",
            format!("{} is outside (0, 1)", scene.run.density_limit),
            "a fraction of the pole density 1/b in (0, 1), default 0.99",
        ));
    }
    let max_particles = scene.run.max_particles;
    if max_particles == 0 {
        return Err(err(
            "run.max_particles",
            "is 0".into(),
            "a whole number >= 1 (default 10000000)",
        ));
    }
    // ---- material ----
    let m = &scene.material;
    for (key, v) in [
        ("material.a", m.a),
        ("material.b", m.b),
        ("material.k", m.k),
        ("material.mass", m.mass),
        ("material.h", m.h),
    ] {
        positive(key, v)?;
    }
    let h_long = m.h_long();
    if !(h_long > m.h) || !h_long.is_finite() {
        return Err(err(
            "material.h_long",
            format!("H = {h_long} is not larger than h = {}", m.h),
            "h_long > h (the paper uses H = 2h; H = h gives no stable drop)",
        ));
    }
    let eos = VdwEos { a: m.a, b: m.b, k: m.k };
    let t_c = eos.critical_temperature();
    if !(m.temperature > 0.0 && m.temperature < t_c) {
        return Err(err(
            "material.temperature",
            format!(
                "T = {} is not below the critical temperature T_c = {t_c:.5}",
                m.temperature
            ),
            &format!("0 < T < {t_c:.5} (T_c = 8a/(27bk))"),
        ));
    }
    let rho_liquid = eos.zero_pressure_liquid_density(m.temperature).ok_or_else(|| {
        err(
            "material.temperature",
            format!("no liquid at zero pressure exists at T = {}", m.temperature),
            "a temperature at which the vdW liquid is stable in vacuum (e.g. 0.3-0.6 for a = 2, b = 0.5)",
        )
    })?;
    // ---- time ----
    positive("time.dt", scene.time.dt)?;
    if !(scene.time.cfl > 0.0 && scene.time.cfl <= 1.0) {
        return Err(err(
            "time.cfl",
            format!("{} is outside (0, 1]", scene.time.cfl),
            "0 < cfl <= 1 (default 0.25)",
        ));
    }
    if let Some(cap) = scene.time.dt_max {
        positive("time.dt_max", cap)?;
    }
    if let Some(relax) = &scene.relax {
        positive("relax.dt", relax.dt)?;
        if !(relax.damping >= 0.0 && relax.damping < 1.0) {
            return Err(err(
                "relax.damping",
                format!("{} is outside [0, 1)", relax.damping),
                "a fraction in [0, 1), default 0.01",
            ));
        }
    }
    // ---- effects ----
    if let Some(v) = &scene.viscosity {
        if v.shear.is_some() && v.kinematic.is_some() {
            return Err(err(
                "viscosity",
                "sets both shear and kinematic".into(),
                "one of viscosity.shear (eta) or viscosity.kinematic (nu)",
            ));
        }
        if let Some(s) = v.shear {
            non_negative("viscosity.shear", s)?;
        }
        if let Some(k) = v.kinematic {
            non_negative("viscosity.kinematic", k)?;
        }
        non_negative("viscosity.bulk", v.bulk)?;
    }
    if let Some(av) = &scene.artificial_viscosity {
        non_negative("artificial_viscosity.beta", av.beta)?;
    }
    if let Some(ac) = &scene.anti_clumping {
        non_negative("anti_clumping.strength", ac.strength)?;
        positive("anti_clumping.range", ac.range)?;
        if ac.range > m.h {
            return Err(err(
                "anti_clumping.range",
                format!("{} is larger than h = {}", ac.range, m.h),
                "0 < range <= h",
            ));
        }
    }
    if let Some(c) = &scene.conduction {
        non_negative("conduction.kappa", c.kappa)?;
        if scene.thermostat.is_some() {
            return Err(err(
                "conduction",
                "has no effect with [thermostat] (isothermal mode holds T fixed)".into(),
                "[conduction] only in energy mode: remove [conduction] or [thermostat]",
            ));
        }
    }
    if let Some(t) = &scene.thermostat {
        if let Some(temp) = t.temperature {
            if !(temp > 0.0 && temp < t_c) {
                return Err(err(
                    "thermostat.temperature",
                    format!("T = {temp} is not in (0, T_c)"),
                    &format!("0 < T < {t_c:.5}"),
                ));
            }
        }
    }
    if let Some(w) = &scene.wall {
        positive("wall.strength", w.strength)?;
        positive("wall.range", w.range)?;
        positive("wall.spacing", w.spacing)?;
        if w.rows == 0 {
            return Err(err("wall.rows", "is 0".into(), "a whole number >= 1"));
        }
        range_pair("wall.x", &w.x)?;
        within_reach("wall.x", &w.x, m.h)?;
        match (&w.z, d) {
            (Some(z), 3) => {
                range_pair("wall.z", z)?;
                within_reach("wall.z", z, m.h)?;
            }
            (None, 3) => return Err(err("wall.z", "is missing in a 3D scene".into(), "[min, max] along z")),
            (Some(_), _) => {
                return Err(err(
                    "wall.z",
                    "is given in a 2D scene".into(),
                    "wall.z only when dimension = 3",
                ))
            }
            (None, _) => {}
        }
        if !w.y.is_finite() {
            return Err(err("wall.y", "is not finite".into(), "a finite number"));
        }
        within_reach("wall.y", &[w.y], m.h)?;
        let wall_particles = estimated_wall_particles(d, w);
        if !(wall_particles <= max_particles as f64) {
            return Err(too_many("wall", "gives", wall_particles, max_particles));
        }
        let terms = barrier_terms(d, w);
        if !(terms <= MAX_BARRIER_TERMS) {
            return Err(err(
                "wall",
                format!(
                    "the barrier check would sum {terms:.2e} core terms (rows {}, range/spacing {:.3})",
                    w.rows,
                    w.range / w.spacing
                ),
                &format!(
                    "at most {MAX_BARRIER_TERMS:.0e} terms: fewer wall.rows or a wall.range of a few wall.spacing (the paper's wall: 2 rows, range 1, spacing 0.4)"
                ),
            ));
        }
    }
    if let Some(g) = &scene.gravity {
        if let Some(gv) = g.g {
            non_negative("gravity.g", gv)?;
        }
    }
    non_negative("checkpoint.every_minutes", scene.checkpoint.every_minutes)?;
    let dec = &scene.decomposition;
    if dec.split_axis.index() >= d {
        return Err(err(
            "decomposition.split_axis",
            format!("{:?} is not an axis of a {d}D scene", dec.split_axis).to_lowercase(),
            if d == 2 {
                "\"x\" or \"y\""
            } else {
                "\"x\", \"y\" or \"z\""
            },
        ));
    }
    if !(dec.skin >= 0.0 && dec.skin <= m.h) {
        return Err(err(
            "decomposition.skin",
            format!("{} is outside [0, material.h = {}]", dec.skin, m.h),
            "a skin between 0 (rebuild every step) and h; about 0.1-0.2 h is fastest",
        ));
    }
    if let Some(dom) = &scene.domain {
        vector("domain.min", &dom.min, d)?;
        vector("domain.max", &dom.max, d)?;
        within_reach("domain.min", &dom.min, m.h)?;
        within_reach("domain.max", &dom.max, m.h)?;
        if dom.min.iter().zip(&dom.max).any(|(a, b)| !(a < b)) {
            return Err(err(
                "domain",
                "min is not below max on every axis".into(),
                "domain.min[k] < domain.max[k]",
            ));
        }
    }
    // ---- drops ----
    if scene.drops.is_empty() {
        return Err(err(
            "drop",
            "no [[drop]] is given".into(),
            "at least one [[drop]] table",
        ));
    }
    let window = liquid_spacing_window(d, &eos, m.temperature, m.h, m.mass);
    for (k, drop) in scene.drops.iter().enumerate() {
        let key = |name: &str| format!("drop.{k}.{name}");
        vector(&key("center"), &drop.center, d)?;
        within_reach(&key("center"), &drop.center, m.h)?;
        if let Some(v) = &drop.velocity {
            vector(&key("velocity"), v, d)?;
            let speed = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(speed <= MAX_SPEED) {
                return Err(err(
                    &key("velocity"),
                    format!("has the speed {speed:e}"),
                    &format!("a speed of at most {MAX_SPEED} (reduced units; the liquid's sound speed is about 5)"),
                ));
            }
        }
        positive(&key("spacing"), drop.spacing)?;
        if !(drop.stretch >= 0.5 && drop.stretch <= 2.0) {
            return Err(err(
                &key("stretch"),
                format!("{} is outside [0.5, 2]", drop.stretch),
                "a stretch factor between 0.5 and 2 (1: none)",
            ));
        }
        if let Some((lo, hi)) = window {
            if !(drop.spacing > lo && drop.spacing < hi) {
                // The lattice sum reaches h/spacing sites each way: only
                // for a spacing near the window (inside it, above 0.05 h).
                let density = if drop.spacing >= 0.05 * m.h {
                    format!("a lattice density {:.4}", lattice_density(d, drop.spacing, m.h, m.mass))
                } else {
                    format!("h/spacing = {:.3e}, a lattice density", m.h / drop.spacing)
                };
                return Err(err(
                    &key("spacing"),
                    format!("{} gives {density} outside the liquid window", drop.spacing),
                    &format!(
                        "{lo:.4} < spacing < {hi:.4} at T = {}, h = {} (density between the spinodal {:.4} and 0.99/b)",
                        m.temperature,
                        m.h,
                        eos.liquid_spinodal(m.temperature).unwrap_or(f64::NAN)
                    ),
                ));
            }
        }
        match drop.shape {
            Shape::Block => {
                let n = drop.n.as_ref().ok_or_else(|| {
                    err(
                        &key("n"),
                        "is missing for a block".into(),
                        &format!("{d} particle counts, e.g. n = [20, 20]"),
                    )
                })?;
                if n.len() != d || n.contains(&0) {
                    return Err(err(
                        &key("n"),
                        format!("{n:?} is not {d} counts >= 1"),
                        &format!("{d} whole numbers >= 1"),
                    ));
                }
                if drop.diameter.is_some() {
                    return Err(err(
                        &key("diameter"),
                        "is given for a block".into(),
                        "diameter only with shape = \"disk\"",
                    ));
                }
            }
            Shape::Disk => {
                let dia = drop
                    .diameter
                    .ok_or_else(|| err(&key("diameter"), "is missing for a disk".into(), "a diameter > spacing"))?;
                if !(dia.is_finite() && dia > drop.spacing) {
                    return Err(err(
                        &key("diameter"),
                        format!("{dia} is not larger than the spacing"),
                        "a diameter > spacing",
                    ));
                }
                if drop.n.is_some() {
                    return Err(err(
                        &key("n"),
                        "is given for a disk".into(),
                        "n only with shape = \"block\"",
                    ));
                }
            }
        }
        match drop.place {
            Placement::OnWall if scene.wall.is_none() => {
                return Err(err(
                    &key("place"),
                    "is \"on_wall\" but the scene has no [wall]".into(),
                    "\"center\" or \"touch_previous\", or add [wall]",
                ));
            }
            Placement::TouchPrevious if k == 0 => {
                return Err(err(
                    &key("place"),
                    "is \"touch_previous\" on the first drop".into(),
                    "\"center\" or \"on_wall\" for drop 0",
                ));
            }
            _ => {}
        }
        if let Some(gap) = drop.gap {
            non_negative(&key("gap"), gap)?;
            within_reach(&key("gap"), &[gap], m.h)?;
        }
    }
    // ---- size: refused before any particle is made ----
    let mut total = scene
        .wall
        .as_ref()
        .map(|w| estimated_wall_particles(d, w))
        .unwrap_or(0.0);
    for (k, drop) in scene.drops.iter().enumerate() {
        let n = estimated_drop_particles(d, drop);
        if !(n <= max_particles as f64) {
            let key = match drop.shape {
                Shape::Block => format!("drop.{k}.n"),
                Shape::Disk => format!("drop.{k}.diameter"),
            };
            return Err(too_many(&key, "gives", n, max_particles));
        }
        total += n;
    }
    if !(total <= max_particles as f64) {
        return Err(too_many(
            "run.max_particles",
            "the drops and the wall have",
            total,
            max_particles,
        ));
    }
    // ---- units ----
    let unit_map = match scene.units.clone() {
        Some(u) => Some(resolve_units(&mut scene, &u, rho_liquid)?),
        None => None,
    };
    // ---- run length ----
    match (scene.run.steps, scene.run.end_time) {
        (Some(_), Some(_)) => {
            return Err(err(
                "run",
                "sets both steps and end_time".into(),
                "one of run.steps, run.end_time (or units.end)",
            ))
        }
        (None, None) => {
            return Err(err(
                "run",
                "sets neither steps nor end_time".into(),
                "one of run.steps, run.end_time (or units.end)",
            ))
        }
        (None, Some(t)) => positive("run.end_time", t)?,
        (Some(_), None) => {}
    }
    // ---- fixed time step against the stability limit ----
    if scene.time.mode == TimeStepMode::Fixed {
        let limit = initial_step_limit(&scene, &eos, rho_liquid);
        if scene.time.dt > limit {
            return Err(err(
                "time.dt",
                format!(
                    "fixed dt {} is above the stability limit {limit:.4} of the initial state",
                    scene.time.dt
                ),
                &format!("dt <= {limit:.4}, or time.mode = \"adaptive\""),
            ));
        }
    }
    if let Some(relax) = &scene.relax {
        // Relaxation starts at rest; only the sound-speed and viscous limits apply.
        let mut at_rest = scene.clone();
        for d in &mut at_rest.drops {
            d.velocity = None;
        }
        let limit = initial_step_limit(&at_rest, &eos, rho_liquid);
        if relax.dt > limit {
            return Err(err(
                "relax.dt",
                format!(
                    "{} is above the stability limit {limit:.4} of the drops at rest",
                    relax.dt
                ),
                &format!("relax.dt <= {limit:.4}"),
            ));
        }
    }
    Ok(Setup {
        scene,
        units: unit_map,
        rho_liquid,
    })
}

/// The time-step limit of docs/model.md §21 for the initial state, estimated from
/// the densest of the lattice and the relaxed liquid, at rest plus the
/// fastest drop: CFL and viscous limits.
pub fn initial_step_limit(scene: &Scene, eos: &VdwEos, rho_liquid: f64) -> f64 {
    let m = &scene.material;
    let h_e = 0.5 * m.h;
    let temperature = scene
        .thermostat
        .as_ref()
        .and_then(|t| t.temperature)
        .unwrap_or(m.temperature);
    let mut c_max: f64 = eos.sound_speed_sq(rho_liquid, temperature).sqrt();
    let mut v_max: f64 = 0.0;
    for drop in &scene.drops {
        let rho = lattice_density(scene.dimension, drop.spacing, m.h, m.mass);
        c_max = c_max.max(eos.sound_speed_sq(rho, temperature).sqrt());
        if let Some(v) = &drop.velocity {
            v_max = v_max.max(v.iter().map(|x| x * x).sum::<f64>().sqrt());
        }
    }
    let mut limit = scene.time.cfl * h_e / (c_max + v_max);
    if let Some(visc) = &scene.viscosity {
        let nu = visc.kinematic.unwrap_or_else(|| visc.shear.unwrap_or(0.0) / rho_liquid);
        if nu > 0.0 {
            limit = limit.min(0.125 * h_e * h_e / nu);
        }
    }
    // The conduction limit of integrate::step_limit, at the liquid density.
    if let Some(c) = scene.conduction.as_ref().filter(|c| c.kappa > 0.0) {
        let heat_capacity = 0.5 * scene.dimension as f64 * m.k;
        limit = limit.min(0.125 * h_e * h_e * rho_liquid * heat_capacity / c.kappa);
    }
    limit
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

fn resolve_units(scene: &mut Scene, u: &Units, rho_liquid: f64) -> Result<UnitMap, SceneError> {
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
        None => units::model_surface_tension(d, m.temperature, m.h).ok_or_else(|| {
            let known: Vec<String> = units::SURFACE_TENSION_TABLE
                .iter()
                .map(|e| format!("(d {}, T {}, h {})", e.0, e.1, e.2))
                .collect();
            err(
                "units.model_surface_tension",
                format!(
                    "no measured model surface tension for d = {d}, T = {}, h = {}",
                    m.temperature, m.h
                ),
                &format!(
                    "a scene at one of {} or an explicit units.model_surface_tension",
                    known.join(", ")
                ),
            )
        })?,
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
    // Write the derived values into the scene (so scene.toml is complete).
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
    Ok(map)
}

#[cfg(test)]
mod tests {
    use crate::scene::{parse, SceneError};
    use std::time::Instant;

    const DISK: &str = "dimension = 2\n[output]\ndir = \"out/x\"\n[run]\nsteps = 10\n[[drop]]\nshape = \"disk\"\ndiameter = 10.0\nspacing = 0.8\ncenter = [0.0, 0.0]\n";
    const WALL: &str = "[wall]\nx = [-20.0, 20.0]\ny = -8.0\n";

    const BLOCK: &str = "dimension = 2\n[output]\ndir = \"out/x\"\n[run]\nsteps = 10\n[[drop]]\nshape = \"block\"\nn = [10, 10]\ncenter = [0.0, 0.0]\n";

    /// Validate DISK (plus `extra` text) with overrides: the error, fast.
    fn refused(extra: &str, sets: &[&str]) -> SceneError {
        refused_in(DISK, extra, sets)
    }

    fn refused_in(base: &str, extra: &str, sets: &[&str]) -> SceneError {
        let started = Instant::now();
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let result = parse(&format!("{base}{extra}"), &sets).and_then(super::validate);
        assert!(
            started.elapsed().as_secs_f64() < 5.0,
            "validation took {:?}",
            started.elapsed()
        );
        let e = result.expect_err("refused");
        let line = e.to_string();
        assert!(!line.contains('\n') && !e.key.is_empty(), "{line}");
        e
    }

    fn accepted(extra: &str, sets: &[&str]) {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        if let Err(e) = parse(&format!("{DISK}{extra}"), &sets).and_then(super::validate) {
            panic!("refused: {e}");
        }
    }

    #[test]
    fn the_base_scenes_are_valid() {
        accepted("", &[]);
        accepted(WALL, &[]);
    }

    #[test]
    fn a_huge_h_is_refused_without_summing_a_huge_lattice() {
        // Fuzzing: h = 1e300 made the error message sum (h/spacing)^2 lattice sites: a hang.
        for h in ["1e300", "1e6"] {
            let e = refused("", &[&format!("material.h={h}"), "decomposition.skin=0.1"]);
            assert_eq!(e.key, "drop.0.spacing", "{e}");
            assert!(e.message.contains("h/spacing"), "{e}");
        }
    }

    #[test]
    fn an_absurd_particle_count_is_refused_before_any_particle_is_made() {
        let e = refused("", &["drop.0.diameter=1e6"]);
        assert_eq!(e.key, "drop.0.diameter");
        assert!(e.message.contains("more than run.max_particles = 10000000"), "{e}");
        // A block whose counts overflow an integer product.
        let e = refused_in(BLOCK, "", &["drop.0.n=[4294967296, 4294967296]"]);
        assert_eq!(e.key, "drop.0.n", "{e}");
        let e = refused_in(
            BLOCK,
            "",
            &[
                "dimension=3",
                "drop.0.center=[0,0,0]",
                "drop.0.spacing=0.83",
                "drop.0.n=[1000000000000, 1000000000000, 1000000000000]",
            ],
        );
        assert_eq!(e.key, "drop.0.n", "{e}");
        // The limit is a key: lower it, or raise it.
        let e = refused("", &["drop.0.diameter=40", "run.max_particles=1000"]);
        assert!(e.message.contains("more than run.max_particles = 1000"), "{e}");
        accepted("", &["drop.0.diameter=40"]);
        let e = refused("", &["run.max_particles=0"]);
        assert_eq!(e.key, "run.max_particles");
        // Drops and wall together.
        let e = refused(WALL, &["run.max_particles=250"]);
        assert_eq!(e.key, "run.max_particles", "{e}");
    }

    #[test]
    fn a_wall_of_absurd_size_or_cost_is_refused() {
        let e = refused(WALL, &["wall.x=[-1e9, 1e9]", "drop.0.center=[0, 0]"]);
        assert!(e.key == "wall.x" || e.key == "wall", "{e}");
        let e = refused(WALL, &["wall.spacing=1e-300"]);
        assert_eq!(e.key, "wall", "{e}");
        assert!(e.message.contains("particles"), "{e}");
        // 10,000 rows: a million particles is allowed, but the barrier
        // check would sum 7e11 terms (hours).
        let e = refused(WALL, &["wall.rows=10000"]);
        assert_eq!(e.key, "wall", "{e}");
        assert!(e.message.contains("barrier check would sum"), "{e}");
        let e = refused(WALL, &["wall.range=1e300"]);
        assert_eq!(e.key, "wall", "{e}");
    }

    #[test]
    fn coordinates_beyond_reach_and_absurd_speeds_are_refused() {
        // Fuzzing: a drop at 1e300 collapsed to a line and ran "fine".
        for (key, set) in [
            ("drop.0.center", "drop.0.center=[1e300, 0]"),
            ("drop.0.center", "drop.0.center=[0, 1e15]"),
            ("wall.y", "wall.y=-1e300"),
            ("wall.x", "wall.x=[-1e300, 1e300]"),
            ("drop.0.gap", "drop.0.gap=1e300"),
        ] {
            let e = refused(WALL, &[set]);
            assert_eq!(e.key, key, "{e}");
        }
        let e = refused("[domain]\nmin = [-1e300, -1e300]\nmax = [1e300, 1e300]\n", &[]);
        assert_eq!(e.key, "domain.min", "{e}");
        accepted("", &["drop.0.center=[200000.0, 0]"]);
        let e = refused("", &["drop.0.velocity=[1e300, 0]"]);
        assert_eq!(e.key, "drop.0.velocity", "{e}");
        accepted("", &["drop.0.velocity=[0, -999]"]);
    }

    #[test]
    fn units_whose_derived_values_overflow_are_refused() {
        let units = "[units]\ndiameter = \"2.8 mm\"\nspeed = \"0.8 m/s\"\nmodel_surface_tension = 2.3\n";
        accepted(units, &[]);
        let e = refused(units, &["units.speed=1e300 m/s"]);
        assert_eq!(e.key, "units", "{e}");
        let e = refused(units, &["units.speed=1e6 m/s"]);
        assert_eq!(e.key, "units.speed", "{e}");
        let e = refused(units, &["units.diameter=1e-300 mm"]);
        assert!(e.key.starts_with("units"), "{e}");
    }
}
