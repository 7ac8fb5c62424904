//! `[output]`, `[run]`, `[checkpoint]` and `[decomposition]`: how the run is
//! carried out and written, none of which changes the physics.

use super::checks::{err, non_negative, positive};
use crate::scene::schema::{CheckpointSection, Decomposition, Output, Run};
use crate::scene::SceneError;

/// `[output]` and the limits of `[run]` (its length is checked after
/// `[units]` has been resolved: `run_length`).
pub(super) fn output_and_run(output: &Output, run: &Run) -> Result<(), SceneError> {
    if output.dir.trim().is_empty() {
        return Err(err("output.dir", "is empty".into(), "a directory path"));
    }
    if output.snapshot_every == 0 {
        return Err(err("output.snapshot_every", "is 0".into(), "a whole number >= 1"));
    }
    if output.diagnostics_every == 0 {
        return Err(err("output.diagnostics_every", "is 0".into(), "a whole number >= 1"));
    }
    if !(run.density_limit > 0.0 && run.density_limit < 1.0) {
        return Err(err(
            "run.density_limit",
            format!("{} is outside (0, 1)", run.density_limit),
            "a fraction of the pole density 1/b in (0, 1), default 0.99",
        ));
    }
    if run.max_particles == 0 {
        return Err(err(
            "run.max_particles",
            "is 0".into(),
            "a whole number >= 1 (default 10000000)",
        ));
    }
    Ok(())
}

/// `[checkpoint]`.
pub(super) fn checkpoint(checkpoint: &CheckpointSection) -> Result<(), SceneError> {
    non_negative("checkpoint.every_minutes", checkpoint.every_minutes)
}

/// `[decomposition]` of a `d`-dimensional scene with smoothing length `h`.
/// The most threads a rank may start: far above any node's cores, a guard
/// against a typo, not a tuning limit.
pub const MAX_THREADS: usize = 1024;
/// The most slabs per column: a guard against a typo, as `MAX_THREADS`.
pub const MAX_SLABS_PER_COLUMN: usize = 1 << 20;

pub(super) fn decomposition(dec: &Decomposition, d: usize, h: f64) -> Result<(), SceneError> {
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
    let second = dec.second_axis_index(d);
    if second >= d || second == dec.split_axis.index() {
        return Err(err(
            "decomposition.second_axis",
            format!(
                "\"{}\" is {} of a {d}D scene",
                format!("{:?}", dec.second_axis.unwrap_or(dec.split_axis)).to_lowercase(),
                if second >= d { "not an axis" } else { "the split_axis" }
            ),
            "an axis of the scene other than decomposition.split_axis",
        ));
    }
    if dec.slabs_per_column > MAX_SLABS_PER_COLUMN {
        return Err(err(
            "decomposition.slabs_per_column",
            format!("{} slabs per column", dec.slabs_per_column),
            &format!("1 (plain slabs, the default), 0 (the most nearly square grid), or a divisor of the rank count up to {MAX_SLABS_PER_COLUMN}"),
        ));
    }
    if !(dec.skin >= 0.0 && dec.skin <= h) {
        return Err(err(
            "decomposition.skin",
            format!("{} is outside [0, material.h = {}]", dec.skin, h),
            "a skin between 0 (rebuild every step) and h; about 0.1-0.2 h is fastest",
        ));
    }
    if !(1..=MAX_THREADS).contains(&dec.threads) {
        return Err(err(
            "decomposition.threads",
            format!("{} threads per rank", dec.threads),
            &format!("an integer from 1 to {MAX_THREADS} (threads per rank; --threads N sets it)"),
        ));
    }
    Ok(())
}

/// The run's length: exactly one of `run.steps` and `run.end_time` (which
/// `[units]` may have set from `units.end`).
pub(super) fn run_length(run: &Run) -> Result<(), SceneError> {
    match (run.steps, run.end_time) {
        (Some(_), Some(_)) => Err(err(
            "run",
            "sets both steps and end_time".into(),
            "one of run.steps, run.end_time (or units.end)",
        )),
        (None, None) => Err(err(
            "run",
            "sets neither steps nor end_time".into(),
            "one of run.steps, run.end_time (or units.end)",
        )),
        (None, Some(t)) => positive("run.end_time", t),
        (Some(_), None) => Ok(()),
    }
}
