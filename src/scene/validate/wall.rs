//! `[wall]`: its values, its extent, and what it costs (particles and the
//! barrier check's sum) before any wall particle is made.

use super::checks::{err, positive, range_pair, too_many, within_reach};
use crate::scene::contact_angle::{self, Resolved};
use crate::scene::schema::{Scene, WallSection};
use crate::scene::SceneError;

/// The barrier check (`wall::wall_barrier`) may sum at most this many core
/// terms (a few seconds); the paper's wall sums 1.6e5 in 2D, 2.7e7 in 3D.
pub const MAX_BARRIER_TERMS: f64 = 1e9;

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
    let depth = 2.0 * wall.range + (rows - 1.0) * s * crate::scene::wall::ROW_GAP_FRACTION;
    let steps = (depth / 0.005).ceil() + 1.0;
    let samples = if dimension == 3 { 256.0 } else { 16.0 };
    samples * steps * patch
}

/// Check `[wall]` of a `d`-dimensional scene with smoothing length `h`.
pub(super) fn wall(w: &WallSection, d: usize, h: f64, max_particles: u64) -> Result<(), SceneError> {
    positive("wall.strength", w.strength)?;
    positive("wall.range", w.range)?;
    positive("wall.spacing", w.spacing)?;
    if w.rows == 0 {
        return Err(err("wall.rows", "is 0".into(), "a whole number >= 1"));
    }
    range_pair("wall.x", &w.x)?;
    within_reach("wall.x", &w.x, h)?;
    match (&w.z, d) {
        (Some(z), 3) => {
            range_pair("wall.z", z)?;
            within_reach("wall.z", z, h)?;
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
    within_reach("wall.y", &[w.y], h)?;
    if let Some(a_w) = w.a_w {
        if !(a_w.is_finite() && a_w >= 0.0) {
            return Err(err(
                "wall.a_w",
                format!("{a_w} is not a finite number >= 0"),
                "the wall attraction a_w >= 0 (0: a wall that only repels; about a/4 gives 100 deg)",
            ));
        }
    }
    if !(w.film_warning.is_finite() && w.film_warning >= 0.0) {
        return Err(err(
            "wall.film_warning",
            format!("{} is not a finite number >= 0", w.film_warning),
            "a film thickness in units of H at which the run log warns (default 2; 0: no warning)",
        ));
    }
    if let Some(angle) = w.contact_angle {
        if !(angle > 0.0 && angle <= 180.0) {
            return Err(err(
                "wall.contact_angle",
                format!("{angle} is not in (0, 180]"),
                "a static contact angle in degrees, above 0 and at most 180 (180: the wall without attraction)",
            ));
        }
    }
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
    Ok(())
}

/// Resolve `wall.contact_angle` into `wall.a_w` (written into the scene, so
/// the resolved scene is self-contained). A given a_w must equal the derived one.
pub(super) fn resolve_adhesion(scene: &mut Scene) -> Result<Option<Resolved>, SceneError> {
    let Some(angle) = scene.wall.as_ref().and_then(|w| w.contact_angle) else {
        return Ok(None);
    };
    // 180 deg is the wall that only repels: a_w = 0, no table needed.
    let resolved = if angle == 180.0 {
        Resolved {
            a_w_over_a: 0.0,
            diameter: f64::NAN,
            between: [(0.0, 180.0); 2],
        }
    } else {
        contact_angle::resolve(scene, angle, contact_angle::calibration_table())?
    };
    let a_w = resolved.a_w_over_a * scene.material.a;
    let wall = scene.wall.as_mut().expect("an angle has a wall");
    if let Some(given) = wall.a_w {
        if (given - a_w).abs() > 1e-9 * a_w.abs().max(1e-300) {
            return Err(err(
                "wall.a_w",
                format!("is {given}, but wall.contact_angle = {angle} resolves to a_w = {a_w:.12}"),
                "one of wall.a_w and wall.contact_angle (or exactly the resolved a_w)",
            ));
        }
    }
    wall.a_w = Some(a_w);
    Ok(Some(resolved))
}
