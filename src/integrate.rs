//! Kick-drift-kick leapfrog and the time-step limits of docs/model.md §21.

use crate::particles::{Kind, Particles};
use crate::physics::Physics;

/// The extremes of the state that the step limits depend on. They are
/// reduced over ranks one by one (each max or min is exact) before the
/// limits are formed, so the step does not depend on the decomposition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateExtremes {
    pub sound_speed_max: f64,
    pub speed_max: f64,
    pub acceleration_max: f64,
    pub density_min: f64,
}

impl StateExtremes {
    /// As a list of maxima (the minimum negated), for one reduction.
    pub fn to_maxima(self) -> [f64; 4] {
        [
            self.sound_speed_max,
            self.speed_max,
            self.acceleration_max,
            -self.density_min,
        ]
    }

    /// The extremes of two parts together.
    pub fn of_both(self, other: Self) -> Self {
        Self {
            sound_speed_max: self.sound_speed_max.max(other.sound_speed_max),
            speed_max: self.speed_max.max(other.speed_max),
            acceleration_max: self.acceleration_max.max(other.acceleration_max),
            density_min: self.density_min.min(other.density_min),
        }
    }

    pub fn from_maxima(m: [f64; 4]) -> Self {
        Self {
            sound_speed_max: m[0],
            speed_max: m[1],
            acceleration_max: m[2],
            density_min: -m[3],
        }
    }
}

/// The extremes over the owned fluid particles of this rank.
pub fn state_extremes<const D: usize>(p: &Particles<D>, physics: &Physics<D>) -> StateExtremes {
    state_extremes_of(p, physics, 0..p.n_owned)
}

/// The extremes over the owned fluid particles of `rows`. Each max and min
/// is exact, so those of a cut into parts, combined (`of_both`), are the
/// whole's.
pub fn state_extremes_of<const D: usize>(
    p: &Particles<D>,
    physics: &Physics<D>,
    rows: std::ops::Range<usize>,
) -> StateExtremes {
    let (mut c_max, mut v_max, mut a_max, mut rho_min) = (0.0f64, 0.0f64, 0.0f64, f64::INFINITY);
    for i in rows {
        if p.kind[i] != Kind::Fluid {
            continue;
        }
        c_max = c_max.max(physics.eos.sound_speed_sq(p.density[i], p.temperature[i]).sqrt());
        v_max = v_max.max(p.velocity[i].norm());
        a_max = a_max.max(p.acceleration[i].norm());
        rho_min = rho_min.min(p.density[i]);
    }
    StateExtremes {
        sound_speed_max: c_max,
        speed_max: v_max,
        acceleration_max: a_max,
        density_min: rho_min,
    }
}

/// The time-step rule of docs/model.md §21: the constants its limits take
/// from the model. The one rule behind both the run's adaptive step
/// (`step_limit`, via `StepRule::of`) and validation's check of a fixed
/// step against the initial state (`scene::validate::initial_step_limit`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRule {
    /// Smoothing length h of the short kernel (h_e = h/2).
    pub h: f64,
    /// CFL number C (`time.cfl`).
    pub cfl: f64,
    /// Dynamic viscosity max(eta, eta_v), shear and bulk; 0 without `[viscosity]`.
    pub viscosity: f64,
    /// Heat conductivity kappa; 0 without `[conduction]`.
    pub kappa: f64,
    /// Specific heat c_v (`physics::eos::heat_capacity`).
    pub heat_capacity: f64,
}

impl StepRule {
    /// The rule of a running simulation.
    pub fn of<const D: usize>(physics: &Physics<D>, cfl: f64) -> Self {
        Self {
            h: physics.short.h,
            cfl,
            viscosity: physics.viscosity.map_or(0.0, |v| v.shear.max(v.bulk)),
            kappa: physics.conduction.map_or(0.0, |c| c.kappa),
            heat_capacity: physics.heat_capacity,
        }
    }

    /// The stability limits of a state with these (global) extremes: CFL with
    /// the vdW sound speed, force, viscous and conduction limits, each
    /// skipped when its rate is zero (infinite without any).
    pub fn limit(&self, e: &StateExtremes) -> f64 {
        let h_e = 0.5 * self.h;
        let (c_max, v_max, a_max, rho_min) = (e.sound_speed_max, e.speed_max, e.acceleration_max, e.density_min);
        let mut limit = f64::INFINITY;
        if c_max + v_max > 0.0 {
            limit = limit.min(self.cfl * h_e / (c_max + v_max));
        }
        if a_max > 0.0 {
            limit = limit.min(0.25 * (h_e / a_max).sqrt());
        }
        let eta = self.viscosity;
        if eta > 0.0 && rho_min.is_finite() {
            limit = limit.min(0.125 * h_e * h_e * rho_min / eta);
        }
        if self.kappa > 0.0 && rho_min.is_finite() {
            limit = limit.min(0.125 * h_e * h_e * rho_min * self.heat_capacity / self.kappa);
        }
        limit
    }
}

/// The stability limits of a state with these (global) extremes
/// (docs/model.md §21): `StepRule::of(physics, cfl).limit(e)`.
pub fn step_limit<const D: usize>(e: &StateExtremes, physics: &Physics<D>, cfl: f64) -> f64 {
    StepRule::of(physics, cfl).limit(e)
}

/// Half kick: v += dt/2 a (and u += dt/2 du/dt in energy mode), fluid only.
pub fn kick<const D: usize>(p: &mut Particles<D>, half_dt: f64, energy_mode: bool) {
    for i in 0..p.n_owned {
        if p.kind[i] != Kind::Fluid {
            continue;
        }
        p.velocity[i] += p.acceleration[i] * half_dt;
        if energy_mode {
            p.internal_energy[i] += p.energy_rate[i] * half_dt;
        }
    }
}

/// Drift: x += dt v, fluid only (wall particles are fixed).
pub fn drift<const D: usize>(p: &mut Particles<D>, dt: f64) {
    for i in 0..p.n_owned {
        if p.kind[i] == Kind::Fluid {
            p.position[i] += p.velocity[i] * dt;
        }
    }
}
