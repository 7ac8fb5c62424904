//! The wetting wall (src/physics/wall.rs, src/physics/plane_wall.rs,
//! docs/model.md, the wetting wall): the plane wall's sheet integrals against
//! their closed forms, the plane wall as the lateral average of the particle
//! wall, its force as the derivative of its potential, and energy and
//! momentum through the solver's step with the wall attraction on.

use crate::support::{self, solver};
use dropmpi::diagnostics::measure;
use dropmpi::domain::Domain;
use dropmpi::kernel::Kernel;
use dropmpi::physics::core::HooverCore;
use dropmpi::physics::plane_wall::{sheet_potential, PlaneWall};
use dropmpi::physics::wall::Adhesion;
use dropmpi::scene::schema::{BarrierCheck, WallSection, WallShape};
use dropmpi::scene::wall::{row_heights, wall_particles};
use nalgebra::SVector;

const CORE: HooverCore = HooverCore {
    strength: 30.0,
    range: 1.0,
};

fn wall_section(shape: WallShape, a_w: Option<f64>) -> WallSection {
    WallSection {
        strength: CORE.strength,
        range: CORE.range,
        spacing: 0.4,
        rows: 2,
        y: 0.0,
        x: vec![-40.0, 40.0],
        z: None,
        barrier_check: BarrierCheck::Refuse,
        shape,
        a_w,
        contact_angle: None,
        film_warning: 2.0,
    }
}

#[test]
fn a_core_sheet_integrates_to_its_closed_form_in_2d_and_3d() {
    // 2D: U = n c sigma (64/315) A^(9/2), 3D: U = n c pi sigma^2 / 20 A^5, A = 1 - d^2/sigma^2.
    let (c, s, n) = (CORE.strength, CORE.range, 2.5);
    let mut worst: f64 = 0.0;
    for k in 0..20 {
        let d = 0.05 * k as f64;
        let a = 1.0 - d * d / (s * s);
        let (u2, du2) = sheet_potential(2, n, &CORE, d);
        let exact2 = n * c * s * 64.0 / 315.0 * a.powf(4.5);
        let slope2 = -n * c * 64.0 / 35.0 * (d / s) * a.powf(3.5);
        let (u3, du3) = sheet_potential(3, n, &CORE, d);
        let exact3 = n * c * std::f64::consts::PI * s * s / 20.0 * a.powi(5);
        let slope3 = -n * c * std::f64::consts::PI / 2.0 * d * a.powi(4);
        for (got, want) in [(u2, exact2), (du2, slope2), (u3, exact3), (du3, slope3)] {
            worst = worst.max((got - want).abs() / (n * c));
        }
    }
    println!("core sheet against its closed form, d in [0, 0.95]: worst error {worst:.2e} (per n c_r)");
    assert!(worst < 1e-10, "worst error {worst:.3e}");
}

/// The particle wall's potential energy and force on a particle of mass m at
/// (x, y), and their average over one wall period in x.
fn particle_wall_average(m: f64, y: f64, adhesion: Option<&Adhesion<2>>) -> (f64, f64) {
    let wall = wall_particles::<2>(&wall_section(WallShape::Particles, None));
    let samples = 64;
    let (mut energy, mut force) = (0.0, 0.0);
    for k in 0..samples {
        let x = SVector::<f64, 2>::new(0.4 * k as f64 / samples as f64, y);
        for w in &wall {
            let x_iw = x - w;
            let r2 = x_iw.norm_squared();
            energy += CORE.potential(r2);
            force += CORE.force(&x_iw, r2)[1];
            if let Some(a) = adhesion {
                energy += a.potential(m, 1.0, r2);
                force += m * a.scale() * a.gradient_term(1.0, &x_iw, r2)[1];
            }
        }
    }
    (energy / samples as f64, force / samples as f64)
}

#[test]
fn the_plane_wall_is_the_particle_wall_averaged_along_it() {
    let adhesion = Adhesion {
        a_w: 0.4,
        kernel: Kernel::<2>::lucy(5.0),
    };
    let section = wall_section(WallShape::Plane, Some(0.4));
    let plane = PlaneWall::new(row_heights(&section), 0.4, 1.0, CORE, Some(adhesion));
    let m = 1.3;
    let mut worst: f64 = 0.0;
    for y in [0.6, 0.8, 1.0, 1.5, 2.5, 4.0, 4.9] {
        let (e_avg, f_avg) = particle_wall_average(m, y, Some(&adhesion));
        let (e, acc) = plane.at(y, m);
        println!(
            "y {y}: particle wall averaged E {e_avg:.8} F {f_avg:.8}; plane E {e:.8} F {:.8}",
            acc * m
        );
        worst = worst.max((e - e_avg).abs()).max((acc * m - f_avg).abs());
    }
    assert!(worst < 1e-6, "plane and averaged particle wall differ by {worst:.3e}");
    // The barrier is the same on every path of a plane wall, and close to the
    // particle wall's weakest (the rows' stagger smooths the corrugation).
    let particle_barrier = dropmpi::scene::wall::wall_barrier(2, &wall_section(WallShape::Particles, None));
    println!(
        "barrier: plane {:.4}, particle wall {particle_barrier:.4}",
        plane.barrier()
    );
    assert!((plane.barrier() / particle_barrier - 1.0).abs() < 0.01);
}

#[test]
fn the_plane_walls_force_is_minus_the_slope_of_its_potential() {
    let adhesion = Adhesion {
        a_w: 0.3,
        kernel: Kernel::<3>::lucy(5.0),
    };
    for d in [2usize, 3] {
        let plane = if d == 2 {
            let a2 = Adhesion {
                a_w: 0.3,
                kernel: Kernel::<2>::lucy(5.0),
            };
            PlaneWall::new::<2>(vec![0.0, -0.2], 0.4, 1.0, CORE, Some(a2))
        } else {
            PlaneWall::new::<3>(vec![0.0, -0.2], 0.4, 1.0, CORE, Some(adhesion))
        };
        let mut worst: f64 = 0.0;
        let e = 1e-6;
        for k in 0..400 {
            let y = -2.0 + 7.5 * k as f64 / 400.0;
            let slope = (plane.at(y + e, 1.0).0 - plane.at(y - e, 1.0).0) / (2.0 * e);
            worst = worst.max((plane.at(y, 1.0).1 + slope).abs());
        }
        println!("{d}D plane wall: |F + dU/dy| at most {worst:.2e} over y in [-2, 5.5]");
        assert!(worst < 1e-5, "{d}D: force and potential slope differ by {worst:.3e}");
    }
}

/// Energy mode: a block of fluid next to a wall that attracts, pulled onto it
/// and bouncing; the total energy (with the wall's potential) against its start.
fn energy_drift_with_wall(shape: &str) -> (f64, f64, f64) {
    let text = format!(
        r#"
dimension = 2
[output]
dir = "/tmp/dropmpi-physics-test-unused"
[run]
steps = 1000
[time]
mode = "fixed"
dt = 0.005
[[drop]]
shape = "block"
n = [10, 10]
spacing = 0.8
center = [0.0, 0.0]
[attraction]
[anti_clumping]
[conduction]
kappa = 1.0
[wall]
strength = 30.0
x = [-30.0, 30.0]
y = -5.2
a_w = 0.4
shape = "{shape}"
"#
    );
    let setup = support::setup(&text);
    let physics = solver::physics::<2>(&setup.scene, setup.rho_liquid);
    assert!(physics.energy_mode() && physics.wall.as_ref().is_some_and(|w| w.adhesion.is_some()));
    let domain = Domain::serial();
    let particles = solver::initial_particles::<2>(&setup, &physics, &domain).expect("initial particles");
    let lo = SVector::<f64, 2>::repeat(-60.0);
    let hi = SVector::<f64, 2>::repeat(60.0);
    let mut sim = solver::simulation(physics, particles, &domain, lo, hi, 0.005);
    for i in 0..sim.particles.n_owned {
        if sim.particles.is_fluid(i) {
            let rho = sim.particles.density[i];
            sim.particles.internal_energy[i] = sim.physics.internal_energy_at(0.4, rho);
        }
    }
    sim.evaluate_forces(true);
    let e0 = measure(&domain, &sim.particles, &sim.physics, &sim.neighbors, Some(-5.2));
    let (mut worst, mut ke_max, mut lowest): (f64, f64, f64) = (0.0, 0.0, f64::INFINITY);
    for _ in 0..1000 {
        sim.step();
        if let Some(bad) = sim.check_state() {
            panic!("state went bad at step {}: {bad:?}", sim.step);
        }
        let d = measure(&domain, &sim.particles, &sim.physics, &sim.neighbors, Some(-5.2));
        worst = worst.max((d.total_energy - e0.total_energy).abs());
        ke_max = ke_max.max(d.kinetic_energy);
        lowest = lowest.min(d.bottom_height);
    }
    println!(
        "energy mode, {shape} wall with a_w 0.4: E0 {:.6}, worst |E - E0| / |E0| {:.3e}; max KE {ke_max:.4}; lowest particle {lowest:.3} above the wall",
        e0.total_energy,
        worst / e0.total_energy.abs()
    );
    (worst / e0.total_energy.abs(), ke_max, lowest)
}

#[test]
fn energy_is_conserved_in_energy_mode_with_the_wall_attraction() {
    for shape in ["particles", "plane"] {
        let (rel, ke_max, lowest) = energy_drift_with_wall(shape);
        // The block starts 1.6 above the wall's core: the attraction must have pulled it down.
        assert!(
            ke_max > 1e-2 && lowest < 1.2,
            "{shape}: the block did not fall onto the wall (max KE {ke_max}, lowest {lowest})"
        );
        assert!(rel < 1e-4, "{shape} wall: worst energy error {rel:.3e}");
    }
}

#[test]
fn a_drop_slides_on_the_plane_wall_with_no_tangential_force() {
    // Gravity tilted by 90 deg is a body force g along +x. A plane wall acts
    // along y only and every fluid force is pairwise, so the x momentum is
    // M g t to round-off: no friction, no stick-slip. The particle wall's
    // corrugation takes some of it (printed, for docs/model.md).
    let mut deficits = Vec::new();
    for shape in ["plane", "particles"] {
        let text = format!(
            r#"
dimension = 2
[output]
dir = "/tmp/dropmpi-physics-test-unused"
[run]
steps = 600
[time]
mode = "fixed"
dt = 0.02
[[drop]]
shape = "disk"
diameter = 12.0
spacing = 0.8
center = [0.0, 0.0]
place = "on_wall"
[attraction]
[anti_clumping]
[viscosity]
shear = 0.5
[thermostat]
[gravity]
g = 0.001
incline = 90.0
[wall]
strength = 30.0
x = [-60.0, 60.0]
a_w = 0.6
shape = "{shape}"
"#
        );
        let setup = support::setup(&text);
        let physics = solver::physics::<2>(&setup.scene, setup.rho_liquid);
        let domain = Domain::serial();
        let particles = solver::initial_particles::<2>(&setup, &physics, &domain).expect("initial particles");
        let lo = SVector::<f64, 2>::repeat(-80.0);
        let hi = SVector::<f64, 2>::repeat(80.0);
        let mut sim = solver::simulation(physics, particles, &domain, lo, hi, 0.02);
        sim.evaluate_forces(true);
        let mass: f64 = (0..sim.particles.n_owned)
            .filter(|&i| sim.particles.is_fluid(i))
            .map(|i| sim.particles.mass[i])
            .sum();
        let p0 = measure(&domain, &sim.particles, &sim.physics, &sim.neighbors, None).momentum[0];
        let mut worst: f64 = 0.0;
        for k in 1..=600 {
            sim.step();
            let p = measure(&domain, &sim.particles, &sim.physics, &sim.neighbors, None).momentum[0];
            let expected = p0 + mass * 0.001 * 0.02 * k as f64;
            worst = worst.max((p - expected).abs() / expected.abs());
        }
        let d = measure(&domain, &sim.particles, &sim.physics, &sim.neighbors, Some(0.0));
        let expected = p0 + mass * 0.001 * 0.02 * 600.0;
        println!(
            "{shape} wall: x momentum at t 12 {:.6e} against M g t {expected:.6e} (ratio {:.6}); worst relative deviation {worst:.2e}; bottom {:.3}",
            d.momentum[0],
            d.momentum[0] / expected,
            d.bottom_height
        );
        deficits.push((shape, worst, d.bottom_height));
    }
    let (_, plane_worst, plane_bottom) = deficits[0];
    assert!(
        plane_bottom < 1.5,
        "the drop left the plane wall (bottom {plane_bottom})"
    );
    assert!(
        plane_worst < 1e-9,
        "plane wall: x momentum deviates from M g t by {plane_worst:.3e}"
    );
}
