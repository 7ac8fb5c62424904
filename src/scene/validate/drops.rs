//! `[[drop]]`: each drop's lattice (centre, speed, spacing in the liquid
//! window), shape and placement, and the particles of all drops and the
//! wall together, estimated before any particle is made.

use super::checks::{err, non_negative, positive, too_many, vector, within_reach, MAX_SPEED};
use super::material::liquid_spacing_window;
use super::wall::estimated_wall_particles;
use crate::physics::eos::VdwEos;
use crate::scene::init::lattice_density;
use crate::scene::schema::{Drop, Material, Placement, Scene, Shape};
use crate::scene::SceneError;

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

/// Every `[[drop]]`, in order, each first its lattice, then its shape and
/// placement.
pub(super) fn drops(scene: &Scene, eos: &VdwEos) -> Result<(), SceneError> {
    let (d, m) = (scene.dimension, &scene.material);
    if scene.drops.is_empty() {
        return Err(err(
            "drop",
            "no [[drop]] is given".into(),
            "at least one [[drop]] table",
        ));
    }
    let window = liquid_spacing_window(d, eos, m.temperature, m.h, m.mass, m.kernel);
    for (k, drop) in scene.drops.iter().enumerate() {
        drop_lattice(k, drop, d, m, eos, window)?;
        drop_shape(k, drop, d, scene.wall.is_some(), m.h)?;
    }
    Ok(())
}

/// Drop `k`'s centre, speed, spacing and stretch; the spacing must lie in
/// the liquid `window` (when the temperature has one).
fn drop_lattice(
    k: usize,
    drop: &Drop,
    d: usize,
    m: &Material,
    eos: &VdwEos,
    window: Option<(f64, f64)>,
) -> Result<(), SceneError> {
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
                format!(
                    "a lattice density {:.4}",
                    lattice_density(d, drop.spacing, m.h, m.mass, m.kernel)
                )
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
    Ok(())
}

/// Drop `k`'s shape (block or disk), its placement and its gap.
fn drop_shape(k: usize, drop: &Drop, d: usize, has_wall: bool, h: f64) -> Result<(), SceneError> {
    let key = |name: &str| format!("drop.{k}.{name}");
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
        Placement::OnWall if !has_wall => {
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
        within_reach(&key("gap"), &[gap], h)?;
    }
    Ok(())
}

/// The particles of each drop, and of all drops and the wall together,
/// against `run.max_particles`: refused before any particle is made.
pub(super) fn size(scene: &Scene) -> Result<(), SceneError> {
    let (d, max_particles) = (scene.dimension, scene.run.max_particles);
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
    Ok(())
}
