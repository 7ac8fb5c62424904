//! The state checks after every step: which owned fluid particle went bad
//! (not finite, at the density pole, below zero temperature, out of the box,
//! behind the wall), the failure all ranks agree on, and the stop that keeps
//! the last good state.

use super::output::Output;
use super::simulation::{Limits, Simulation, StateFailure};
use super::RunError;
use crate::particles::{Kind, OwnedState, Particles};
use crate::physics::Physics;
use std::ops::Range;

/// What is wrong with owned fluid particle i, if anything: (quantity, detail).
/// Reads particle i alone, so the rows of a thread block can be checked
/// apart (`first_failure`).
fn particle_problem<const D: usize>(
    p: &Particles<D>,
    physics: &Physics<D>,
    limits: &Limits<D>,
    i: usize,
) -> Option<(&'static str, String)> {
    let x = p.position[i];
    if x.iter().chain(p.velocity[i].iter()).any(|v| !v.is_finite()) || !p.internal_energy[i].is_finite() {
        return Some((
            "position/velocity/internal_energy",
            "is not finite (NaN or infinite)".into(),
        ));
    }
    let limit = limits.density_limit;
    let stop = physics.eos.density_stop(limit);
    if !(p.density[i] < stop) {
        let detail = if physics.eos.continued_above.is_some() {
            format!(
                    "{:.6} reached 2 x {limit}/b = {stop:.4} (the continued EOS has no pole; particles piled up; run.density_limit)",
                    p.density[i]
                )
        } else {
            format!(
                    "{:.6} reached {limit}/b = {stop:.4} (the vdW pole is at 1/b; run.density_limit; material.continued_above continues the EOS past it)",
                    p.density[i]
                )
        };
        return Some(("density", detail));
    }
    // Energy mode: near the pole the vdW adiabat is steep (T ~ rho/(1 - b rho)
    // in 2D), so a particle whose density falls from 1.78 to 1.5 cools by
    // a factor 2.7; without viscosity or conduction to heat it back, T
    // can reach 0 and below (u < -a rho*), where the pressure turns
    // negative and the particles clump: garbage, not physics.
    if physics.energy_mode() && !(p.temperature[i] > 0.0) {
        let detail = format!(
                "{:.6} fell to or below 0 (energy mode: expansion cooled the particle; material.caloric_density = \"long\" or [conduction] keep it warmer, [thermostat] holds T; docs/stability.md)",
                p.temperature[i]
            );
        return Some(("temperature", detail));
    }
    let bounds = limits.bounds;
    if bounds.outside(&x) {
        let detail = format!(
            "{:?} left the domain [{:?}, {:?}]",
            x.as_slice(),
            bounds.min.as_slice(),
            bounds.max.as_slice()
        );
        return Some(("position", detail));
    }
    let wall = limits.wall.filter(|w| w.behind(&x))?;
    let detail = format!(
        "y = {:.4} is behind the wall (bottom row at y = {:.4}): the wall leaked",
        x[1], wall.bottom
    );
    Some(("position", detail))
}

/// The bad owned fluid particle of `rows` with the lowest id, if any, as a
/// failure at `step`. The lowest id does not depend on how the rows are cut
/// (ranks, thread blocks): `first_of` of the parts is that of the whole.
pub fn first_failure<const D: usize>(
    p: &Particles<D>,
    physics: &Physics<D>,
    limits: &Limits<D>,
    rows: Range<usize>,
    step: u64,
) -> Option<StateFailure> {
    let mut first: Option<StateFailure> = None;
    for i in rows {
        if p.kind[i] != Kind::Fluid {
            continue;
        }
        let found = particle_problem(p, physics, limits, i).map(|(quantity, detail)| StateFailure {
            step,
            particle: p.id[i],
            quantity,
            detail,
        });
        first = first_of(first, found);
    }
    first
}

/// The failure with the lower particle id of two (either may be None).
pub fn first_of(a: Option<StateFailure>, b: Option<StateFailure>) -> Option<StateFailure> {
    match (a, b) {
        (Some(a), Some(b)) => Some(if b.particle < a.particle { b } else { a }),
        (a, b) => a.or(b),
    }
}

impl<const D: usize> Simulation<'_, D> {
    /// The first bad particle of this rank, in id order, if any.
    pub fn check_state(&self) -> Option<StateFailure> {
        let n = self.particles.n_owned;
        first_failure(&self.particles, &self.physics, &self.limits, 0..n, self.step)
    }
}

/// After `close_step`: the failure with the lowest particle id over all
/// ranks, described the same on every rank (None when no rank found one).
/// Collective only when some rank failed (every rank knows that flag).
pub fn shared_failure<const D: usize>(sim: &Simulation<D>, with_step: bool) -> Option<String> {
    if !sim.failed_somewhere {
        return None;
    }
    sim.domain.first_message(sim.failure.clone().map(|f| {
        let step = if with_step {
            format!("step {}: ", f.step)
        } else {
            String::new()
        };
        (
            f.particle,
            format!("{step}particle {}: {} {}", f.particle, f.quantity, f.detail),
        )
    }))
}

/// The last state that passed the checks, kept after every step (in reused
/// memory) so that a run going bad can write it.
pub struct LastGood<const D: usize> {
    state: OwnedState<D>,
    time: f64,
}

impl<const D: usize> LastGood<D> {
    pub fn of(sim: &Simulation<D>) -> Self {
        Self {
            state: sim.particles.owned_state(),
            time: sim.time,
        }
    }

    pub fn save(&mut self, sim: &Simulation<D>) {
        sim.particles.save_owned_state(&mut self.state);
        self.time = sim.time;
    }

    /// The state went bad: restore the last good state, write it as a
    /// snapshot, and describe the failure. Collective.
    pub fn stop(&self, sim: &mut Simulation<D>, failure: String, output: &mut Output<D>) -> RunError {
        sim.particles.restore(&self.state);
        sim.step -= 1;
        sim.time = self.time;
        sim.migrate();
        sim.evaluate_forces(true);
        let _ = output.flush_rows();
        let kept = match output.snapshot(sim) {
            Ok(()) => format!(
                "last good state (step {}) written to snapshots/snap_{:08}.h5",
                sim.step, sim.step
            ),
            Err(RunError::Io(e)) => format!("could not write the last good state: {e}"),
            Err(_) => "could not write the last good state".into(),
        };
        RunError::Unstable(format!("the run became unstable at {failure}; {kept}"))
    }
}
