//! The checks shared by the sections: one `SceneError` line each.

use crate::scene::SceneError;

pub(super) fn err(key: &str, message: String, allowed: &str) -> SceneError {
    SceneError::new(key, &message, allowed)
}

pub(super) fn positive(key: &str, value: f64) -> Result<(), SceneError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(err(key, format!("{value} is not positive"), "a finite number > 0"))
    }
}

pub(super) fn non_negative(key: &str, value: f64) -> Result<(), SceneError> {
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

pub(super) fn vector(key: &str, values: &[f64], dimension: usize) -> Result<(), SceneError> {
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

pub(super) fn within_reach(key: &str, values: &[f64], h: f64) -> Result<(), SceneError> {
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

pub(super) fn range_pair(key: &str, values: &[f64]) -> Result<(), SceneError> {
    if values.len() != 2 || !(values[0] < values[1]) || values.iter().any(|v| !v.is_finite()) {
        return Err(err(
            key,
            format!("{values:?} is not [min, max] with min < max"),
            "[min, max], finite, min < max",
        ));
    }
    Ok(())
}

/// A scene of more particles than `run.max_particles` (drops or wall).
pub(super) fn too_many(key: &str, what: &str, estimate: f64, limit: u64) -> SceneError {
    err(
        key,
        format!("{what} about {estimate:.3e} particles, more than run.max_particles = {limit}"),
        &format!(
            "at most {limit} particles in the scene (drops and wall; raise run.max_particles if so many are meant: the limit guards against a typo such as a diameter of 1e6)"
        ),
    )
}
