//! Kick-drift-kick leapfrog and the time-step limits of physics.md §9.

use crate::particles::{Kind, Particles};
use crate::physics::Physics;

/// The stability limits of the current state of the owned fluid particles:
/// CFL with the vdW sound speed, force, viscous and conduction limits.
pub fn step_limit<const D: usize>(p: &Particles<D>, physics: &Physics<D>, cfl: f64) -> f64 {
    let h_e = 0.5 * physics.short.h;
    let (mut c_max, mut v_max, mut a_max, mut rho_min) = (0.0f64, 0.0f64, 0.0f64, f64::INFINITY);
    for i in 0..p.n_owned {
        if p.kind[i] != Kind::Fluid {
            continue;
        }
        c_max = c_max.max(physics.eos.sound_speed_sq(p.density[i], p.temperature[i]).sqrt());
        v_max = v_max.max(p.velocity[i].norm());
        a_max = a_max.max(p.acceleration[i].norm());
        rho_min = rho_min.min(p.density[i]);
    }
    let mut limit = f64::INFINITY;
    if c_max + v_max > 0.0 {
        limit = limit.min(cfl * h_e / (c_max + v_max));
    }
    if a_max > 0.0 {
        limit = limit.min(0.25 * (h_e / a_max).sqrt());
    }
    if let Some(v) = &physics.viscosity {
        let eta = v.shear.max(v.bulk);
        if eta > 0.0 && rho_min.is_finite() {
            limit = limit.min(0.125 * h_e * h_e * rho_min / eta);
        }
    }
    if let Some(c) = &physics.conduction {
        if c.kappa > 0.0 && rho_min.is_finite() {
            limit = limit.min(0.125 * h_e * h_e * rho_min * physics.heat_capacity / c.kappa);
        }
    }
    limit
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
