//! Conservation through whole steps of the solver's own step: momentum in
//! vacuum to round-off, and the energy in energy mode (with and without
//! heat conduction).

use dropmpi::diagnostics::measure;
use dropmpi::domain::Domain;
use dropmpi::particles::{Kind, Particles};
use nalgebra::SVector;

use crate::support::{self, solver, Lcg};
use crate::{physics_2d, total_force, total_momentum};

#[test]
fn momentum_conserved_to_round_off() {
    let mut rng = Lcg::new(21);
    let mut p = Particles::<2>::default();
    let (nx, ny, s) = (12usize, 12usize, 0.8);
    let mut id = 0u64;
    for ky in 0..ny {
        for kx in 0..nx {
            let x = SVector::<f64, 2>::new(kx as f64 * s, ky as f64 * s) + rng.vector::<2>(-0.12, 0.12);
            let v = rng.vector::<2>(-0.3, 0.3);
            p.push(id, Kind::Fluid, 0, 1.0, x, v, 0.0);
            id += 1;
        }
    }
    let crowded = (0..p.len())
        .flat_map(|i| (0..i).map(move |j| (i, j)))
        .filter(|&(i, j)| (p.position[i] - p.position[j]).norm() < 0.7)
        .count();
    assert!(
        crowded > 0,
        "the jittered lattice must have pairs inside the anti-clumping range"
    );
    let physics = physics_2d(true, Some((0.1, 0.05)), Some(1.0), true, Some(0.4));
    let domain = Domain::serial();
    let lo = SVector::<f64, 2>::repeat(-50.0);
    let hi = SVector::<f64, 2>::repeat(60.0);
    let mut sim = solver::simulation(physics, p, &domain, lo, hi, 0.01);

    let (f, f_abs) = total_force(&sim.particles);
    println!(
        "sum m a = {:.3e} (|.|), sum |m a| = {f_abs:.4}; ratio {:.3e}; {crowded} crowded pairs",
        f.norm(),
        f.norm() / f_abs
    );
    assert!(f_abs > 1.0, "forces must not vanish: sum |m a| = {f_abs}");
    assert!(
        f.norm() <= 1e-12 * f_abs,
        "sum m a = {:?} against sum |m a| = {f_abs}",
        f
    );

    let (p0, p0_abs) = total_momentum(&sim.particles);
    let mut worst = 0.0f64;
    for _ in 0..100 {
        sim.step();
        assert!(sim.check_state().is_none(), "state went bad at step {}", sim.step);
        let (pk, _) = total_momentum(&sim.particles);
        worst = worst.max((pk - p0).norm());
    }
    let (p1, _) = total_momentum(&sim.particles);
    let (f1, f1_abs) = total_force(&sim.particles);
    println!(
        "momentum drift over 100 steps: {:.3e} (worst {worst:.3e}) against sum |m v| = {p0_abs:.4}: {:.3e} relative; final sum m a / sum |m a| = {:.3e}",
        (p1 - p0).norm(),
        (p1 - p0).norm() / p0_abs,
        f1.norm() / f1_abs
    );
    assert!(
        worst <= 1e-12 * p0_abs,
        "momentum changed by {worst:e}, sum |m v| = {p0_abs}"
    );
    assert!(f1.norm() <= 1e-12 * f1_abs);
}

// ---- energy conservation in energy mode ----

fn energy_drift(extra: &str, steps: usize, dt: f64) -> (f64, f64, f64, f64, f64) {
    let text = format!(
        r#"
dimension = 2
[output]
dir = "/tmp/dropmpi-physics-test-unused"
[run]
steps = {steps}
[time]
mode = "fixed"
dt = {dt}
[[drop]]
shape = "block"
n = [10, 10]
spacing = 0.8
center = [0.0, 0.0]
[attraction]
[anti_clumping]
{extra}
"#
    );
    let setup = support::setup(&text);
    let physics = solver::physics::<2>(&setup.scene, setup.rho_liquid);
    assert!(physics.energy_mode() && physics.viscosity.is_none() && physics.artificial_viscosity.is_none());
    assert_eq!(physics.heat_capacity, 1.0);
    let domain = Domain::serial();
    let particles = solver::initial_particles::<2>(&setup, &physics, &domain).expect("initial particles");
    let n = particles.n_owned;
    assert!(n >= 100);
    let lo = SVector::<f64, 2>::repeat(-60.0);
    let hi = SVector::<f64, 2>::repeat(60.0);
    let mut sim = solver::simulation(physics, particles, &domain, lo, hi, dt);
    // As run_dimension: u = c_v T0 - a rho of the initial density, then re-evaluate.
    for i in 0..sim.particles.n_owned {
        let rho = sim.particles.density[i];
        sim.particles.internal_energy[i] = sim.physics.internal_energy_at(0.4, rho);
    }
    sim.evaluate_forces(true);
    for i in 0..sim.particles.n_owned {
        assert!(
            (sim.particles.temperature[i] - 0.4).abs() < 1e-12,
            "T0 of particle {i} is {}",
            sim.particles.temperature[i]
        );
    }
    let e0 = measure(&domain, &sim.particles, &sim.physics, &sim.neighbors, None);
    let mut worst: f64 = 0.0;
    let mut ke_max: f64 = 0.0;
    let mut pot_max: f64 = 0.0;
    let mut rho_max: f64 = 0.0;
    for _ in 0..steps {
        sim.step();
        if let Some(bad) = sim.check_state() {
            panic!("state went bad at step {}: {bad:?}", sim.step);
        }
        let d = measure(&domain, &sim.particles, &sim.physics, &sim.neighbors, None);
        worst = worst.max((d.total_energy - e0.total_energy).abs());
        ke_max = ke_max.max(d.kinetic_energy);
        pot_max = pot_max.max(d.potential_energy);
        rho_max = rho_max.max(d.max_density);
    }
    let e1 = measure(&domain, &sim.particles, &sim.physics, &sim.neighbors, None);
    let t_mean = sim.particles.temperature.iter().sum::<f64>() / n as f64;
    println!(
        "energy mode {extra:?}, dt {dt}, {steps} steps: E0 = {:.6}, E_end = {:.6}, rel drift {:.3e} (worst {:.3e}); max KE {ke_max:.4}, max core potential {pot_max:.3e}, max density {rho_max:.4}, mean T end {t_mean:.4}",
        e0.total_energy,
        e1.total_energy,
        (e1.total_energy - e0.total_energy).abs() / e0.total_energy.abs(),
        worst / e0.total_energy.abs()
    );
    assert!(ke_max > 1e-2, "the block must move (max KE {ke_max})");
    (e0.total_energy, e1.total_energy, worst, ke_max, rho_max)
}

#[test]
fn energy_conserved_in_energy_mode() {
    let (e0, e1, worst, _, _) = energy_drift("", 1000, 0.005);
    let rel = (e1 - e0).abs() / e0.abs();
    assert!(rel < 1e-4, "|E_end - E_0| / |E_0| = {rel:.3e} (E0 {e0}, E_end {e1})");
    assert!(worst / e0.abs() < 1e-4, "worst energy error {:.3e}", worst / e0.abs());
}

#[test]
fn energy_conserved_in_energy_mode_with_conduction() {
    let (e0, e1, worst, _, _) = energy_drift("[conduction]\nkappa = 1.0", 1000, 0.005);
    let rel = (e1 - e0).abs() / e0.abs();
    assert!(
        rel < 1e-4,
        "with conduction: |E_end - E_0| / |E_0| = {rel:.3e} (E0 {e0}, E_end {e1})"
    );
    assert!(
        worst / e0.abs() < 1e-4,
        "with conduction: worst energy error {:.3e}",
        worst / e0.abs()
    );
}

#[test]
fn energy_conserved_in_energy_mode_with_the_continued_eos() {
    // A second block, set down compressed (spacing 0.74: its summation density
    // starts above rho_x = 0.9/b = 1.8), expands through the continued branch;
    // u = c_v T - a rho* keeps the bookkeeping exact for any repulsive factor.
    let second = "[[drop]]\nshape = \"block\"\nn = [10, 10]\nspacing = 0.74\ncenter = [25.0, 0.0]";
    let extra = format!("[material]\ncontinued_above = 0.9\n{second}");
    let (e0, e1, worst, _, rho_max) = energy_drift(&extra, 1000, 0.005);
    assert!(
        rho_max > 1.8,
        "the block never passed rho_x = 1.8 (max density {rho_max}): the test would not test the continuation"
    );
    let rel = (e1 - e0).abs() / e0.abs();
    assert!(rel < 1e-4, "continued EOS: |E_end - E_0| / |E_0| = {rel:.3e}");
    assert!(
        worst / e0.abs() < 1e-4,
        "continued EOS: worst energy error {:.3e}",
        worst / e0.abs()
    );
}
