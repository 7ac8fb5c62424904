//! When a run writes a checkpoint and when it stops: by steps, by the wall
//! clock, on SIGUSR1 (checkpoint, go on) and SIGTERM (checkpoint, stop), and
//! the end condition of the scene. The requests travel in the end-of-step
//! reduction (`Simulation::close_step`), so every rank sees them at the
//! same step; the root's clock decides the timer.

use super::output::Output;
use super::simulation::Simulation;
use super::RunError;
use crate::scene::schema::Scene;
use crate::signals;
use std::time::Instant;

/// Requests for a checkpoint, per rank before the reduction and for the
/// whole run after it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Requests {
    /// `checkpoint.every_minutes` has passed since the last one (root's clock).
    pub timer: bool,
    /// SIGUSR1: checkpoint and go on.
    pub usr1: bool,
    /// SIGTERM: checkpoint and stop.
    pub term: bool,
}

impl Requests {
    /// As 0/1 values for the max-reduction.
    pub fn to_maxima(self) -> [f64; 3] {
        [self.timer, self.usr1, self.term].map(|b| f64::from(u8::from(b)))
    }

    pub fn from_maxima([timer, usr1, term]: [f64; 3]) -> Self {
        Self {
            timer: timer > 0.0,
            usr1: usr1 > 0.0,
            term: term > 0.0,
        }
    }

    pub fn any(self) -> bool {
        self.timer || self.usr1 || self.term
    }
}

/// The scene's end: a step count, or an end time landed on exactly.
#[derive(Clone, Copy, Debug)]
pub struct End {
    pub steps: Option<u64>,
    pub time: Option<f64>,
}

impl End {
    pub fn from_scene(scene: &Scene) -> Self {
        Self {
            steps: scene.run.steps,
            time: scene.run.end_time,
        }
    }

    pub fn reached<const D: usize>(&self, sim: &Simulation<D>) -> bool {
        match (self.steps, self.time) {
            (Some(n), _) => sim.step >= n,
            (None, Some(t)) => sim.time >= t * (1.0 - 1e-12),
            (None, None) => true,
        }
    }

    /// Shorten the next step so that the run lands exactly on its end time.
    pub fn land<const D: usize>(&self, sim: &mut Simulation<D>) {
        if let (None, Some(t)) = (self.steps, self.time) {
            sim.dt = sim.dt.min(t - sim.time);
        }
    }

    /// The fraction done of a run that started at (`step`, `time`).
    pub fn progress<const D: usize>(&self, sim: &Simulation<D>, start_step: u64, start_time: f64) -> f64 {
        match (self.steps, self.time) {
            (Some(n), _) => (sim.step - start_step) as f64 / (n.saturating_sub(start_step)).max(1) as f64,
            (_, Some(t)) => (sim.time - start_time) / (t - start_time).max(1e-300),
            _ => 1.0,
        }
    }
}

/// The checkpoint schedule of a run.
pub struct CheckpointSchedule {
    /// `checkpoint.every_steps` (0: not by steps).
    every_steps: u64,
    /// `checkpoint.every_minutes` in seconds (0: not by time).
    every_seconds: f64,
    /// The step at or after which the next checkpoint by steps is due.
    next_step: u64,
    /// When the last checkpoint was written (or the run started).
    last_written: Instant,
    /// A checkpoint asked for (by steps, clock or signal) and not yet written.
    due: bool,
    /// Stop after the due checkpoint (SIGTERM).
    stop_after: bool,
}

impl CheckpointSchedule {
    /// The schedule from step `start_step` on; installs the signal handlers.
    pub fn new(scene: &Scene, start_step: u64) -> Self {
        signals::install();
        let every_steps = scene.checkpoint.every_steps;
        Self {
            every_steps,
            every_seconds: scene.checkpoint.every_minutes * 60.0,
            next_step: if every_steps > 0 {
                start_step + every_steps
            } else {
                u64::MAX
            },
            last_written: Instant::now(),
            due: false,
            stop_after: false,
        }
    }

    /// This rank's requests for the coming step's reduction.
    pub fn local_requests(&self, is_root: bool) -> Requests {
        Requests {
            timer: is_root
                && self.every_seconds > 0.0
                && self.last_written.elapsed().as_secs_f64() >= self.every_seconds,
            usr1: signals::take_usr1(),
            term: signals::term_requested(),
        }
    }

    /// After a step: note what became due, and write the checkpoint now.
    /// It stores the positions the lists were built from, so a restart
    /// continues bit for bit from any step, and writing it changes nothing
    /// in the run. Returns `RunError::Stopped` after the checkpoint of a
    /// SIGTERM.
    pub fn after_step<const D: usize>(
        &mut self,
        sim: &mut Simulation<D>,
        output: &mut Output<D>,
        final_step: bool,
    ) -> Result<(), RunError> {
        if sim.step >= self.next_step || sim.requests.any() {
            self.due = true;
            self.stop_after |= sim.requests.term;
        }
        if !self.due || final_step {
            return Ok(());
        }
        output.checkpoint(sim)?;
        self.due = false;
        self.last_written = Instant::now();
        if self.every_steps > 0 {
            while self.next_step <= sim.step {
                self.next_step += self.every_steps;
            }
        }
        if self.stop_after {
            return Err(RunError::Stopped(format!(
                "stopped on SIGTERM at step {} (t = {}); resume with --restart {}",
                sim.step,
                sim.time,
                output.checkpoint_path().display()
            )));
        }
        Ok(())
    }
}
