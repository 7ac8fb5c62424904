//! What a run tells while it goes and when it ends: a progress line every
//! ten seconds (rank 0) and the final report (speed, time per part of the
//! step, rebuilds, load imbalance, the final state).

use super::schedule::End;
use super::simulation::Simulation;
use crate::diagnostics::Diagnostics;
use crate::scene::units::UnitMap;
use std::time::Instant;

/// Accumulated wall-clock time of the parts of a step.
#[derive(Clone, Copy, Debug, Default)]
pub struct PassTimers {
    pub communication: f64,
    pub neighbours: f64,
    pub density_pass: f64,
    pub heat_flux_pass: f64,
    pub force_pass: f64,
    /// The attraction's sums: a part of `force_pass`.
    pub attraction: f64,
    /// Snapshots, diagnostics rows and checkpoints.
    pub output: f64,
}

impl PassTimers {
    /// Seconds of computing (search and passes), without communication.
    pub fn busy(&self) -> f64 {
        self.neighbours + self.density_pass + self.heat_flux_pass + self.force_pass
    }

    /// "name share%" entries of the largest parts, against `total` seconds.
    pub fn report(&self, total: f64) -> String {
        let parts = [
            ("communication", self.communication),
            ("neighbour search", self.neighbours),
            ("pass 1 (densities)", self.density_pass),
            ("pass 2 (heat flux)", self.heat_flux_pass),
            ("pass 3 (forces)", self.force_pass),
            ("output (snapshots, diagnostics, checkpoints)", self.output),
        ];
        let rest = total - parts.iter().map(|p| p.1).sum::<f64>();
        let share = |t: f64| 100.0 * t / total.max(1e-12);
        let mut text: Vec<String> = parts
            .iter()
            .filter(|p| p.1 > 0.0)
            .map(|&(name, t)| match name {
                // A part of pass 3, not a part of its own: the shares of the
                // line without it still add up to 100 %.
                "pass 3 (forces)" if self.attraction > 0.0 => format!(
                    "{name} {:.1}%; of pass 3, the attraction {:.1}%",
                    share(t),
                    share(self.attraction)
                ),
                _ => format!("{name} {:.1}%", share(t)),
            })
            .collect();
        text.push(format!(
            "integration and the rest {:.1}%",
            100.0 * rest.max(0.0) / total.max(1e-12)
        ));
        text.join("; ")
    }
}

/// Seconds between progress lines.
const REPORT_EVERY_SECONDS: f64 = 10.0;

/// The clock of the stepping loop, from its first step.
pub struct Progress {
    started: Instant,
    last_line: Instant,
    start_step: u64,
    start_time: f64,
    n_fluid: u64,
    units: Option<UnitMap>,
}

impl Progress {
    /// Start the clock, and reset the simulation's timers and rebuild count:
    /// only the loop is timed, not the set-up's force evaluations.
    pub fn start<const D: usize>(sim: &mut Simulation<D>, n_fluid: u64, units: Option<UnitMap>) -> Self {
        sim.timers = PassTimers::default();
        sim.rebuilds = 0;
        sim.attraction_terms = 0;
        Self {
            started: Instant::now(),
            last_line: Instant::now(),
            start_step: sim.step,
            start_time: sim.time,
            n_fluid,
            units,
        }
    }

    /// Rank 0, every ten seconds: step, time, dt, speed and ETA.
    pub fn tell<const D: usize>(&mut self, sim: &Simulation<D>, end: &End) {
        if !sim.domain.is_root() || self.last_line.elapsed().as_secs_f64() <= REPORT_EVERY_SECONDS {
            return;
        }
        self.last_line = Instant::now();
        let elapsed = self.started.elapsed().as_secs_f64();
        let rate = ((sim.step - self.start_step) as f64 * self.n_fluid as f64) / elapsed;
        // Progress of this run (a restart starts part of the way).
        let progress = end.progress(sim, self.start_step, self.start_time);
        let eta = elapsed * (1.0 - progress) / progress.max(1e-9);
        let physical = self
            .units
            .map(|u| format!(" ({:.3} ms)", sim.time * u.time * 1e3))
            .unwrap_or_default();
        log::info!(
            "step {} t = {:.4}{physical} dt = {:.3e} {:.3e} fluid particle-steps/s, ETA {:.0} s",
            sim.step,
            sim.time,
            sim.dt,
            rate,
            eta
        );
    }

    /// The end-of-run report (collective: sums and gathers over the ranks).
    pub fn report<const D: usize>(&self, sim: &Simulation<D>, last: &Diagnostics) {
        let domain = sim.domain;
        let wall = self.started.elapsed().as_secs_f64();
        let steps = sim.step - self.start_step;
        let pairs = domain.global_sum_u64(sim.pairs_visited);
        let attraction_terms = domain.global_sum_u64(sim.attraction_terms);
        // Load imbalance in time: max/mean over ranks of the time spent in the
        // passes and the search (waiting at reductions and exchanges excluded).
        let busy = domain.all_gather_f64(&[sim.timers.busy()]);
        let busy_imbalance =
            busy.iter().cloned().fold(0.0, f64::max) / (busy.iter().sum::<f64>() / busy.len() as f64).max(1e-12);
        let excluded = domain.global_sum_u64(sim.excluded);
        let partners = domain.global_max(sim.decomposition.partners().len() as f64);
        if !domain.is_root() {
            return;
        }
        log::info!(
            "done: {steps} steps to t = {:.5} in {wall:.2} s; {:.3e} fluid particle-steps/s, {:.3e} neighbour pairs/s",
            sim.time,
            steps as f64 * self.n_fluid as f64 / wall.max(1e-12),
            pairs as f64 / wall.max(1e-12)
        );
        log::info!("time per part (rank 0): {}", sim.timers.report(wall));
        if attraction_terms > 0 {
            log::info!(
                "attraction: {:.4e} pair terms per step (a pair inside a thread block once, across a block's edge or with a ghost once on each side)",
                attraction_terms as f64 / steps.max(1) as f64
            );
        }
        log::info!(
            "neighbour lists rebuilt {} times in {} steps; load imbalance (max/mean busy time over ranks) {busy_imbalance:.3}",
            sim.rebuilds,
            sim.step
        );
        if domain.size > 1 {
            let d = &sim.decomposition;
            log::info!(
                "exchanges: {}; halo partners per rank at most {partners}; migrations {} to the partners, {} all-to-all",
                d.mode.name(),
                d.migrations_to_partners,
                d.migrations_to_all
            );
        }
        log::info!(
            "final state: kinetic energy {:.6e}, total energy {:.6e}, max density {:.4}, spread {:.3}, apex {:.3}, {} fluid particles ({excluded} excluded in this run)",
            last.kinetic_energy,
            last.total_energy,
            last.max_density,
            last.spread_diameter,
            last.apex_height,
            last.n_fluid
        );
    }
}
