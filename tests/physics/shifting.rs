//! Particle shifting (src/physics/shifting.rs, docs/model.md §27): no shift
//! in the interior of a uniform lattice, the limiter and the free-surface
//! rule, and what one shifted step of the solver does to a small drop:
//! the shift is applied as computed, velocities stay, and the centre of
//! mass and the energy move (measured and printed, not asserted: shifting
//! conserves neither).

use dropmpi::diagnostics::measure;
use dropmpi::domain::Domain;
use dropmpi::particles::{Kind, Particles};
use dropmpi::physics::shifting::Shifting;
use dropmpi::physics::Physics;
use dropmpi::threads::RowBlocks;
use nalgebra::SVector;

use crate::support::{solver, Lcg};
use crate::{bare_physics, physics_2d};

/// The zero shift.
const Z: SVector<f64, 2> = SVector::<f64, 2>::new(0.0, 0.0);

/// Ten times the default A (0.01, the value of the measurements in docs/model.md §27), f = 0.05, surface 0.9.
const STRONG: Shifting = Shifting {
    coefficient: 0.01,
    max_fraction: 0.05,
    surface: 0.9,
};

#[test]
fn the_shift_is_limited_and_zero_at_the_surface() {
    let h = 2.5;
    let s = STRONG;
    // Small gradient: -A h^2 grad C exactly.
    let g = SVector::<f64, 2>::new(0.3, -0.4);
    let dr = s.shift(h, 1.0, &g);
    assert_eq!(dr, g * (-0.01 * h * h));
    // Large gradient: cut to f h along -grad C.
    let big = SVector::<f64, 2>::new(30.0, -40.0);
    let dr = s.shift(h, 1.0, &big);
    println!("|dr| of a large gradient: {:.15} (limit f h = {})", dr.norm(), 0.05 * h);
    assert!((dr.norm() - 0.05 * h).abs() <= 1e-15);
    assert!((dr.normalize() + big.normalize()).norm() <= 1e-15);
    // At the free surface (C below 0.9), or with C not a number: none.
    assert_eq!(s.shift(h, 0.899, &big), Z);
    assert_eq!(s.shift(h, f64::NAN, &big), Z);
    assert_eq!(s.shift(h, 0.9, &g), g * (-0.01 * h * h));
}

/// A square lattice of n x n points at spacing s, all fluid at rest.
fn lattice(n: usize, s: f64) -> Particles<2> {
    let mut p = Particles::<2>::default();
    for ky in 0..n {
        for kx in 0..n {
            let x = SVector::<f64, 2>::new(kx as f64 * s, ky as f64 * s);
            p.push((ky * n + kx) as u64, Kind::Fluid, 0, 1.0, x, Z, 0.0);
        }
    }
    p
}

#[test]
fn a_uniform_lattice_interior_is_not_shifted() {
    // 30 x 30 at spacing 0.8, h 2.5: the particles more than 2h from the
    // edge see whole neighbourhoods of neighbours with whole neighbourhoods,
    // so all their rho_j are the lattice's and grad C = 0 by symmetry.
    let (n, s) = (30usize, 0.8);
    let physics = Physics {
        shifting: Some(STRONG),
        ..physics_2d(false, None, None, false, Some(0.4))
    };
    let h = physics.short.h;
    let domain = Domain::serial();
    let lo = SVector::<f64, 2>::repeat(-20.0);
    let hi = SVector::<f64, 2>::repeat(50.0);
    let sim = solver::simulation(physics, lattice(n, s), &domain, lo, hi, 0.01);
    let p = &sim.particles;
    let mut shift = Vec::new();
    sim.physics
        .shifting_pass(p, &sim.neighbors, &RowBlocks::single(p.n_owned), &mut shift);
    assert_eq!(shift.len(), p.n_owned);
    let edge = (n - 1) as f64 * s;
    let (mut interior, mut grad_max, mut dr_max, mut c_err) = (0usize, 0.0f64, 0.0f64, 0.0f64);
    let mut edge_shifted = 0usize;
    for (i, dr) in shift.iter().enumerate() {
        let x = p.position[i];
        let margin = x[0].min(x[1]).min(edge - x[0]).min(edge - x[1]);
        let (c, grad_c) = sim.physics.concentration(p, &sim.neighbors, i);
        if margin > 2.0 * h {
            interior += 1;
            grad_max = grad_max.max(grad_c.norm());
            dr_max = dr_max.max(dr.norm());
            c_err = c_err.max((c - 1.0).abs());
        } else if *dr != Z {
            edge_shifted += 1;
        }
    }
    println!(
        "uniform lattice {n} x {n}, spacing {s}, h {h}: {interior} interior particles, max |grad C| {grad_max:.3e}, max |dr| {dr_max:.3e}, max |C - 1| {c_err:.3e}; {edge_shifted} particles within 2h of the edge shifted"
    );
    assert!(interior >= 100, "{interior} interior particles");
    assert!(grad_max <= 1e-12, "max |grad C| in the interior {grad_max:e}");
    assert!(dr_max <= 1e-12, "max |dr| in the interior {dr_max:e}");
    // The interior's C is the Shepard sum of a uniform lattice: 1.
    assert!(c_err <= 1e-12, "max |C - 1| in the interior {c_err:e}");
    assert!(edge_shifted > 0, "the lattice's edge layers are shifted");
}

/// Lattice points of a disk of radius `radius` at spacing `s`, each moved
/// by a uniform random offset of at most `jitter` per axis.
fn jittered_disk(radius: f64, s: f64, jitter: f64, seed: u64) -> Particles<2> {
    let mut rng = Lcg::new(seed);
    let mut p = Particles::<2>::default();
    let k = (radius / s).ceil() as i64 + 1;
    let mut id = 0u64;
    for ky in -k..=k {
        for kx in -k..=k {
            let x = SVector::<f64, 2>::new((kx as f64 + 0.5) * s, (ky as f64 + 0.5) * s);
            if x.norm() <= radius {
                let x = x + rng.vector::<2>(-jitter, jitter);
                p.push(id, Kind::Fluid, 0, 1.0, x, Z, 0.0);
                id += 1;
            }
        }
    }
    p
}

fn centre_of_mass(p: &Particles<2>) -> SVector<f64, 2> {
    let mut sum = SVector::<f64, 2>::zeros();
    let mut mass = 0.0;
    for i in 0..p.n_owned {
        sum += p.position[i] * p.mass[i];
        mass += p.mass[i];
    }
    sum / mass
}

fn angular_momentum(p: &Particles<2>) -> f64 {
    (0..p.n_owned)
        .map(|i| p.mass[i] * (p.position[i][0] * p.velocity[i][1] - p.position[i][1] * p.velocity[i][0]))
        .sum()
}

#[test]
fn one_shifted_step_of_a_perturbed_drop() {
    // The formation physics (attraction, beta 1, anti-clumping core,
    // isothermal T 0.4) on a disk near the liquid's density, jittered.
    let shifting = STRONG;
    let plain_physics: Physics<2> = physics_2d(true, None, Some(1.0), true, Some(0.4));
    let shifted_physics = Physics {
        shifting: Some(shifting),
        ..plain_physics.clone()
    };
    assert!(bare_physics::<2>().shifting.is_none());
    let particles = jittered_disk(6.0, 0.75, 0.1, 27);
    let n = particles.n_owned;
    let domain = Domain::serial();
    let lo = SVector::<f64, 2>::repeat(-40.0);
    let hi = SVector::<f64, 2>::repeat(40.0);
    let dt = 0.01;
    let mut plain = solver::simulation(plain_physics, particles.clone(), &domain, lo, hi, dt);
    let mut shifted = solver::simulation(shifted_physics, particles, &domain, lo, hi, dt);
    plain.step();
    shifted.step();
    assert!(plain.check_state().is_none() && shifted.check_state().is_none());
    let (a, b) = (&plain.particles, &shifted.particles);
    assert_eq!(a.id[..n], b.id[..n], "both keep the same storage order");

    // The shifts of the state after the step, as the step computed them:
    // the unshifted run's state is the shifted run's before its shift.
    let mut shift = Vec::new();
    shifted
        .physics
        .shifting_pass(a, &plain.neighbors, &RowBlocks::single(a.n_owned), &mut shift);
    assert_eq!(shift.len(), n);
    let h = shifted.physics.short.h;
    let limit = shifting.max_fraction * h;
    let centre = centre_of_mass(a);
    let (mut surface, mut moved, mut at_limit) = (0usize, 0usize, 0usize);
    let (mut outward_next, mut n_next, mut outward_bulk, mut n_bulk) = (0.0, 0usize, 0.0, 0usize);
    let mut dr_max = 0.0f64;
    for (i, &dr) in shift.iter().enumerate() {
        // Applied as computed, bit for bit; the velocities are not touched.
        assert_eq!(b.position[i], a.position[i] + dr, "particle {}", a.id[i]);
        assert_eq!(b.velocity[i], a.velocity[i], "particle {}", a.id[i]);
        let (c, _) = shifted.physics.concentration(a, &plain.neighbors, i);
        dr_max = dr_max.max(dr.norm());
        assert!(
            dr.norm() <= limit * (1.0 + 1e-12),
            "|dr| = {} > f h = {limit}",
            dr.norm()
        );
        if c < shifting.surface {
            surface += 1;
            assert_eq!(dr, Z, "surface particle {} (C = {c}) moved", a.id[i]);
            continue;
        }
        if dr != Z {
            moved += 1;
        }
        if dr.norm() >= limit * (1.0 - 1e-12) {
            at_limit += 1;
        }
        let outward = dr.dot(&(a.position[i] - centre).normalize());
        if c < 0.98 {
            outward_next += outward;
            n_next += 1;
        } else {
            outward_bulk += outward;
            n_bulk += 1;
        }
    }
    // What shifting does not conserve: the centre of mass and the angular
    // momentum (positions move, velocities stay), and the energy of the new
    // positions (forces and densities evaluated again).
    let com_drift = centre_of_mass(b) - centre_of_mass(a);
    let l_change = angular_momentum(b) - angular_momentum(a);
    plain.evaluate_forces(true);
    shifted.evaluate_forces(true);
    let e_plain = measure(&domain, &plain.particles, &plain.physics, &plain.neighbors, None);
    let e_shifted = measure(&domain, &shifted.particles, &shifted.physics, &shifted.neighbors, None);
    println!(
        "one shifted step (A {}, f {}, surface {}) of a jittered disk of {n}: {surface} surface particles not moved, {moved} moved, {at_limit} at the limit; max |dr| {dr_max:.4e} (limit {limit}); mean outward dr {:.3e} for {n_next} particles with C in [0.9, 0.98), {:.3e} for {n_bulk} with C >= 0.98",
        shifting.coefficient,
        shifting.max_fraction,
        shifting.surface,
        outward_next / n_next.max(1) as f64,
        outward_bulk / n_bulk.max(1) as f64,
    );
    println!(
        "not conserved: centre-of-mass drift {:.3e} ({:.3e}, {:.3e}); angular momentum change {l_change:.3e}; energy of the shifted state {:.6} against {:.6} unshifted: change {:.3e} (kinetic energy {:.3e}, internal {:.6} -> {:.6}, potential {:.3e} -> {:.3e})",
        com_drift.norm(),
        com_drift[0],
        com_drift[1],
        e_shifted.total_energy,
        e_plain.total_energy,
        e_shifted.total_energy - e_plain.total_energy,
        e_plain.kinetic_energy,
        e_plain.internal_energy,
        e_shifted.internal_energy,
        e_plain.potential_energy,
        e_shifted.potential_energy,
    );
    assert!(surface > 0 && moved > 0, "{surface} surface particles, {moved} moved");
    assert_eq!(e_shifted.kinetic_energy, e_plain.kinetic_energy);
    assert!(e_shifted.total_energy.is_finite() && com_drift.norm().is_finite());
}
