//! The driver: prepares the initial state (`setup/`, or a checkpoint), then
//! steps until the scene's end, checking the state, writing output and
//! checkpoints and telling its progress after every step; then the report.
//! The loop below reads as the step list of docs/parallel.md.

pub mod film_watch;
pub mod health;
pub mod output;
pub mod progress;
pub mod schedule;
pub mod simulation;
mod start;

use crate::diagnostics::Diagnostics;
use crate::domain::Domain;
use crate::scene::validate::Setup;
use crate::scene::SceneError;
use health::{shared_failure, LastGood};
use output::Output;
use progress::Progress;
use schedule::{CheckpointSchedule, End};
use std::path::{Path, PathBuf};

/// Why a run ended early.
#[derive(Debug)]
pub enum RunError {
    /// Bad input found while building the initial state (exit 2).
    Scene(SceneError),
    /// The state went bad (exit 3); the last good snapshot was written.
    Unstable(String),
    /// Output could not be written (exit 1).
    Io(String),
    /// Stopped on SIGTERM after writing a checkpoint (exit 4).
    Stopped(String),
}

/// What the run produced (for the command line and tests).
pub struct RunSummary {
    pub steps: u64,
    pub time: f64,
    pub output_dir: PathBuf,
    pub last: Diagnostics,
}

/// Run a validated scene to its end in this domain, writing to `output_dir`.
pub fn run_scene(
    setup: &Setup,
    domain: &Domain,
    output_dir: &Path,
    restart: Option<&Path>,
) -> Result<RunSummary, RunError> {
    match setup.scene.dimension {
        2 => run_dimension::<2>(setup, domain, output_dir, restart),
        3 => run_dimension::<3>(setup, domain, output_dir, restart),
        d => Err(RunError::Scene(SceneError::new(
            "dimension",
            &format!("{d} is not supported"),
            "2 or 3",
        ))),
    }
}

fn run_dimension<const D: usize>(
    setup: &Setup,
    domain: &Domain,
    output_dir: &Path,
    restart_from: Option<&Path>,
) -> Result<RunSummary, RunError> {
    let scene = &setup.scene;
    // Prepare: the initial state (or the checkpoint's), checked, and only
    // then the output directory.
    let start::Start {
        mut sim,
        restart_step,
        n_total,
        n_fluid,
    } = start::prepare::<D>(setup, domain, restart_from)?;
    let mut output = Output::create(setup, &sim, output_dir, restart_step, n_total as usize)?;
    // A restart's step was written by the run that made the checkpoint.
    let mut last = match restart_step {
        None => {
            output.snapshot(&sim)?;
            output.row(&sim)?
        }
        Some(_) => output.measure(&sim),
    };
    let mut schedule = CheckpointSchedule::new(scene, sim.step);
    let end = End::from_scene(scene);
    if domain.is_root() {
        log::info!(
            "{n_total} particles ({n_fluid} fluid); dt = {:.4e}; writing to {}",
            sim.dt,
            output_dir.display()
        );
    }
    let mut film = scene.wall.as_ref().and_then(|w| {
        // The scene's drop diameter, or for other scenes the diameter of the
        // fluid's volume at the liquid density.
        let diameter = match scene.drops.as_slice() {
            [one] if one.diameter.is_some() => one.diameter.unwrap_or_default(),
            _ => film_watch::equivalent_diameter(D, n_fluid as f64 * scene.material.mass / setup.rho_liquid),
        };
        film_watch::FilmWatch::new(w.film_warning, scene.material.h_long(), diameter, D, setup.units)
    });
    let mut progress = Progress::start(&mut sim, n_fluid, setup.units);
    let mut good = LastGood::of(&sim);
    while !end.reached(&sim) {
        // Step: the requests ride on the step's closing reduction.
        end.land(&mut sim);
        sim.local_requests = schedule.local_requests(domain.is_root());
        sim.step();
        // Health: a bad state stops the run with the last good one written.
        if let Some(failure) = shared_failure(&sim, true) {
            return Err(good.stop(&mut sim, failure, &mut output));
        }
        good.save(&sim);
        // Output, then the checkpoint (which may stop a SIGTERM'd run).
        let final_step = end.reached(&sim);
        let clock = std::time::Instant::now();
        if sim.step.is_multiple_of(scene.output.diagnostics_every) || final_step {
            last = output.row(&sim)?;
            let warning = film.as_mut().and_then(|f| f.observe(&last, sim.step, sim.time));
            if let (Some(w), true) = (warning, domain.is_root()) {
                log::warn!("{w}");
            }
        }
        if sim.step.is_multiple_of(scene.output.snapshot_every) || final_step {
            output.snapshot(&sim)?;
        }
        schedule.after_step(&mut sim, &mut output, final_step)?;
        sim.timers.output += clock.elapsed().as_secs_f64();
        progress.tell(&sim, &end);
    }
    output.flush_rows_agreed()?;
    progress.report(&sim, &last);
    if let (Some(line), true) = (film.as_ref().and_then(|f| f.report()), domain.is_root()) {
        log::warn!("{line}");
    }
    Ok(RunSummary {
        steps: sim.step,
        time: sim.time,
        output_dir: output_dir.to_path_buf(),
        last,
    })
}
