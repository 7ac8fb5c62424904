//! The integrator (src/integrate.rs, docs/model.md §21) on a few hand-made
//! particles: the half kick and the drift move only owned fluid particles,
//! kick-drift-kick is exact for a constant acceleration, the state extremes
//! skip walls, excluded particles and ghosts, and each of the four step
//! limits binds in its turn. Every value below is exact in binary, so the
//! tests compare bits.

use dropmpi::integrate::{drift, kick, state_extremes, step_limit, StateExtremes};
use dropmpi::particles::{Kind, Particles};
use dropmpi::physics::conduction::Conduction;
use dropmpi::physics::viscosity::Viscosity;
use dropmpi::physics::Physics;
use nalgebra::SVector;

use crate::bare_physics;

type V = SVector<f64, 2>;

/// Two fluid particles, a wall particle, an excluded particle and a fluid
/// ghost, each with an acceleration and du/dt as a force pass leaves them.
fn hand_made() -> Particles<2> {
    let mut p = Particles::<2>::default();
    p.push(0, Kind::Fluid, 0, 1.0, V::new(0.0, 0.0), V::new(1.0, 2.0), 1.0);
    p.push(1, Kind::Wall, -1, 1.0, V::new(5.0, -1.0), V::new(1.0, 1.0), 0.0);
    p.push(2, Kind::Excluded, 0, 1.0, V::new(50.0, 0.0), V::new(2.0, 0.0), 0.5);
    p.push(3, Kind::Fluid, 0, 2.0, V::new(-1.0, 3.0), V::new(-0.5, 0.0), -2.0);
    p.push_ghost(4, Kind::Fluid, 1.0, V::new(2.0, 2.0), V::new(1.0, 1.0));
    let rates = [
        (V::new(0.5, -1.0), 0.25),
        (V::new(3.0, 3.0), 1.0),
        (V::new(1.0, 1.0), 1.0),
        (V::new(-2.0, 4.0), -0.5),
        (V::new(1.0, 1.0), 1.0),
    ];
    for (i, (a, du)) in rates.into_iter().enumerate() {
        p.acceleration[i] = a;
        p.energy_rate[i] = du;
    }
    p
}

#[test]
fn a_half_kick_changes_only_owned_fluid_velocities_and_energies() {
    let mut p = hand_made();
    kick(&mut p, 0.25, true);
    println!("kick by 0.25: v {:?}, u {:?}", p.velocity, p.internal_energy);
    // v += 0.25 a, u += 0.25 du/dt for particles 0 and 3.
    assert_eq!(p.velocity[0], V::new(1.125, 1.75));
    assert_eq!(p.internal_energy[0], 1.0625);
    assert_eq!(p.velocity[3], V::new(-1.0, 1.0));
    assert_eq!(p.internal_energy[3], -2.125);
    // The wall, the excluded particle and the ghost keep theirs.
    assert_eq!(p.velocity[1], V::new(1.0, 1.0));
    assert_eq!(p.velocity[2], V::new(2.0, 0.0));
    assert_eq!(p.velocity[4], V::new(1.0, 1.0));
    assert_eq!(p.internal_energy[1..3], [0.0, 0.5]);
    assert_eq!(p.internal_energy[4], 0.0);
    // Isothermal (no energy mode): the same velocities, u untouched.
    let mut q = hand_made();
    kick(&mut q, 0.25, false);
    assert_eq!(q.velocity, p.velocity);
    assert_eq!(q.internal_energy, hand_made().internal_energy);
}

#[test]
fn a_drift_moves_only_owned_fluid_particles() {
    let mut p = hand_made();
    drift(&mut p, 0.5);
    println!("drift by 0.5: x {:?}", p.position);
    // x += 0.5 v.
    assert_eq!(p.position[0], V::new(0.5, 1.0));
    assert_eq!(p.position[3], V::new(-1.25, 3.0));
    // A wall particle never moves, even with a velocity; nor does an
    // excluded one (frozen where it left) or a ghost (its owner drifts it).
    assert_eq!(p.position[1], V::new(5.0, -1.0));
    assert_eq!(p.position[2], V::new(50.0, 0.0));
    assert_eq!(p.position[4], V::new(2.0, 2.0));
    assert_eq!(p.velocity, hand_made().velocity, "a drift changes no velocity");
}

/// Kick, drift, kick with the acceleration held: x0 + v0 dt + a dt^2 / 2
/// and v0 + a dt exactly (u likewise, u0 + dt du/dt).
#[test]
fn kick_drift_kick_is_exact_for_a_constant_acceleration() {
    let mut p = hand_made();
    let dt = 0.5;
    kick(&mut p, 0.5 * dt, true);
    drift(&mut p, dt);
    kick(&mut p, 0.5 * dt, true);
    println!("one step of 0.5: x0 {:?}, v0 {:?}", p.position[0], p.velocity[0]);
    // Particle 0: x = (0.5 + 0.0625, 1 - 0.125), v = (1 + 0.25, 2 - 0.5).
    assert_eq!(p.position[0], V::new(0.5625, 0.875));
    assert_eq!(p.velocity[0], V::new(1.25, 1.5));
    assert_eq!(p.internal_energy[0], 1.125);
    // Particle 3: x = (-1 - 0.25 - 0.25, 3 + 0 + 0.5), v = (-0.5 - 1, 0 + 2).
    assert_eq!(p.position[3], V::new(-1.5, 3.5));
    assert_eq!(p.velocity[3], V::new(-1.5, 2.0));
    assert_eq!(p.internal_energy[3], -2.25);
}

#[test]
fn state_extremes_are_over_owned_fluid_particles_only() {
    let mut p = hand_made();
    p.resize_derived(false, false, false);
    // (density, temperature, velocity, acceleration) of each particle.
    let state = [
        // c^2 = 0.5 / (1 - 0.5 * 1.75)^2 - 2 * 2 * 1.75 = 32 - 7 = 25.
        (1.75, 0.5, V::new(3.0, 4.0), V::new(0.0, -2.0)),
        // A wall particle: none of it counts.
        (1.9, 10.0, V::new(100.0, 0.0), V::new(100.0, 0.0)),
        // Excluded: neither does its density.
        (0.1, 0.5, V::new(0.0, 0.0), V::new(0.0, 0.0)),
        // c^2 = 0.5 / 0.25 - 4 = -2: clipped to 0 (inside the spinodal).
        (1.0, 0.5, V::new(0.0, 1.0), V::new(6.0, 8.0)),
        // The ghost is its owner's.
        (0.2, 10.0, V::new(100.0, 0.0), V::new(100.0, 0.0)),
    ];
    for (i, (rho, t, v, a)) in state.into_iter().enumerate() {
        p.density[i] = rho;
        p.temperature[i] = t;
        p.velocity[i] = v;
        p.acceleration[i] = a;
    }
    let physics: Physics<2> = bare_physics();
    let e = state_extremes(&p, &physics);
    println!("extremes {e:?}");
    let expected = StateExtremes {
        sound_speed_max: 5.0,
        speed_max: 5.0,
        acceleration_max: 10.0,
        density_min: 1.0,
    };
    assert_eq!(e, expected);
    // One reduction over ranks: the minimum travels negated.
    assert_eq!(e.to_maxima(), [5.0, 5.0, 10.0, -1.0]);
    assert_eq!(StateExtremes::from_maxima(e.to_maxima()), e);
    // Its step limit at CFL 0.25: 0.25 (h/2) / (c + v) = 0.25 * 1.25 / 10.
    assert_eq!(step_limit(&e, &physics, 0.25), 0.03125);
}

#[test]
fn each_step_limit_binds_in_its_turn() {
    // h = 2.5: h_e = 1.25, h_e^2 = 1.5625.
    let mut physics: Physics<2> = Physics {
        viscosity: Some(Viscosity { shear: 0.1, bulk: 0.5 }),
        conduction: Some(Conduction { kappa: 2.0 }),
        ..bare_physics()
    };
    assert_eq!(physics.heat_capacity, 1.0);
    let mut e = StateExtremes {
        sound_speed_max: 3.0,
        speed_max: 1.0,
        acceleration_max: 4.0,
        density_min: 1.5,
    };
    // CFL: 0.25 h_e / (c + v) = 0.3125 / 4.
    let cfl = step_limit(&e, &physics, 0.25);
    // Force: 0.25 sqrt(h_e / a) = 0.25 sqrt(0.3125), once the sound and flow are still.
    e.sound_speed_max = 0.0;
    e.speed_max = 0.0;
    let force = step_limit(&e, &physics, 0.25);
    // Conduction: 0.125 h_e^2 rho_min c_v / kappa = 0.29296875 / 2, once nothing accelerates.
    e.acceleration_max = 0.0;
    let conduction = step_limit(&e, &physics, 0.25);
    // Viscous: 0.125 h_e^2 rho_min / max(shear, bulk) = 0.29296875 / 0.5: the bulk
    // viscosity counts (with the shear alone it would be 2.9296875).
    physics.conduction = None;
    let viscous = step_limit(&e, &physics, 0.25);
    println!("limits: CFL {cfl}, force {force}, conduction {conduction}, viscous {viscous}");
    assert_eq!(cfl, 0.078125);
    assert_eq!(force, 0.25 * 0.3125f64.sqrt());
    assert!((force - 0.139_754_248_593_736_86).abs() < 1e-15, "{force}");
    assert_eq!(conduction, 0.146484375);
    assert_eq!(viscous, 0.5859375);
    // Without fluid (rho_min infinite) the density-bound limits do not apply.
    e.density_min = f64::INFINITY;
    physics.conduction = Some(Conduction { kappa: 2.0 });
    assert_eq!(step_limit(&e, &physics, 0.25), f64::INFINITY);
    // Nothing moving and no diffusive effect: no limit.
    e.density_min = 1.5;
    assert_eq!(step_limit(&e, &bare_physics::<2>(), 0.25), f64::INFINITY);
}
