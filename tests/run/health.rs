//! The run's health checks: a state that goes bad stops the run with exit 3
//! and keeps the last good state; leaving the domain box stops it, or with
//! `domain.escape = "exclude"` excludes the particles that left; a NaN is
//! caught naming the particle and the quantity.

use dropmpi::domain::Domain;
use std::path::PathBuf;

use crate::support::{self, solver, Snapshot, DROP};

/// Write the small scene `body` (support::scene_text) with `steps` steps into
/// a scratch directory, run it serially; returns (exit code, stderr, output dir).
fn run_small(name: &str, body: &str, steps: u32) -> (Option<i32>, String, PathBuf) {
    let dir = support::scratch("run", name);
    let out = dir.join("out");
    let file = dir.join("scene.toml");
    let text = support::scene_text(&out, body).replace("steps = 20", &format!("steps = {steps}"));
    std::fs::write(&file, text).unwrap();
    let result = support::dropmpi([&file]);
    let stderr = String::from_utf8_lossy(&result.stderr).into_owned();
    (result.status.code(), stderr, out)
}

/// A collapsing 44x44 block (no relaxation) focuses into the density pole:
/// the run must stop with exit 3 naming particle, step and quantity, and keep
/// the last good state as a snapshot.
#[test]
fn density_pole_stops_the_run_and_keeps_the_last_good_state() {
    let body = "[time]\nmode = \"fixed\"\ndt = 0.01\n[[drop]]\nshape = \"block\"\nn = [44, 44]\ncenter = [0.0, 0.0]\n[attraction]\n[artificial_viscosity]\n[anti_clumping]\n[thermostat]\n";
    let (code, stderr, out) = run_small("pole", body, 1000);
    assert_eq!(code, Some(3), "{stderr}");
    let line = stderr.lines().find(|l| l.starts_with("error:")).expect("an error line");
    let step: u64 = line
        .split("at step ")
        .nth(1)
        .unwrap()
        .split(':')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(line.contains(": particle ") && line.contains("density"), "{line}");
    let kept = out.join(format!("snapshots/snap_{:08}.h5", step - 1));
    assert!(kept.exists(), "last good snapshot {kept:?} missing: {line}");
    let rho = Snapshot::open(&kept).column::<f64>("density");
    let max = rho.iter().cloned().fold(f64::MIN, f64::max);
    assert!(max < 1.98 && max > 1.9, "last good state max density {max}");
}

/// The small block at 3 per unit time towards the box's face at x = 8.
fn leaving(escape: &str) -> String {
    format!(
        "[domain]\nmin = [-8.0, -8.0]\nmax = [8.0, 8.0]\n{escape}{}",
        DROP.replace("center = [0.0, 0.0]", "center = [0.0, 0.0]\nvelocity = [3.0, 0.0]")
    )
}

#[test]
fn leaving_the_domain_stops_the_run() {
    let (code, stderr, _) = run_small("domain", &leaving(""), 400);
    assert_eq!(code, Some(3), "{stderr}");
    assert!(stderr.contains("left the domain"), "{stderr}");
}

/// `domain.escape = "exclude"`: the particles that leave the box are frozen
/// just outside it as kind 2 (one warning each), the run goes on to its end,
/// and the fluid count falls by as many.
#[test]
fn leaving_the_domain_with_escape_exclude_excludes_the_particles() {
    let (code, stderr, out) = run_small("domain-exclude", &leaving("escape = \"exclude\"\n"), 400);
    assert_eq!(code, Some(0), "{stderr}");
    let warnings = stderr.matches("excluded from the run").count();
    assert!(warnings > 0, "{stderr}");
    let last = Snapshot::open(&out.join("snapshots/snap_00000400.h5"));
    let kind = last.column::<u8>("kind");
    let x = last.rows("position");
    let excluded: Vec<usize> = (0..kind.len()).filter(|&i| kind[i] == 2).collect();
    assert_eq!(excluded.len(), warnings, "one warning per excluded particle");
    for &i in &excluded {
        // Frozen where it left: beyond the face, by less than one step's travel.
        assert!(x[[i, 0]] > 8.0 && x[[i, 0]] < 8.5, "particle {i} at {}", x[[i, 0]]);
    }
    let csv = support::diagnostics(&out);
    let n_fluid = csv["n_fluid"].clone();
    assert_eq!(n_fluid[0] as usize - *n_fluid.last().unwrap() as usize, excluded.len());
    assert_eq!(*csv["n_excluded"].last().unwrap() as usize, excluded.len());
    // Each keeps the velocity it left with (moving out, +x), so the momentum
    // it carried stays in the budget: no wall, no gravity, so it is constant.
    let v = last.rows("velocity");
    for &i in &excluded {
        assert!(v[[i, 0]] > 0.0, "particle {i} has velocity {}", v[[i, 0]]);
    }
    let px = &csv["momentum_x"];
    assert!(px.iter().all(|p| p.is_finite()), "momentum_x {px:?}");
    let drift = px.iter().map(|p| (p - px[0]).abs()).fold(0.0, f64::max);
    assert!(
        drift <= 1e-10 * px[0].abs(),
        "momentum_x drifted by {drift:e} of {}",
        px[0]
    );
    assert!(csv["excluded_energy"].last().unwrap().abs() > 0.0);
}

/// A NaN in the state is caught by the run-time check, naming particle and quantity.
#[test]
fn nan_state_is_reported() {
    let text = "dimension = 2\n[output]\ndir = \"unused\"\n[run]\nsteps = 1\n[[drop]]\nshape = \"block\"\nn = [5, 5]\ncenter = [0.0, 0.0]\n[attraction]\n[thermostat]\n";
    let setup = support::setup(text);
    let physics = solver::physics::<2>(&setup.scene, setup.rho_liquid);
    let domain = Domain::serial();
    let particles = solver::initial_particles::<2>(&setup, &physics, &domain).unwrap();
    let lo = nalgebra::SVector::<f64, 2>::repeat(-50.0);
    let hi = nalgebra::SVector::<f64, 2>::repeat(50.0);
    let mut sim = solver::simulation(physics, particles, &domain, lo, hi, 0.01);
    assert!(sim.check_state().is_none());
    let victim = 7;
    sim.particles.velocity[victim][1] = f64::NAN;
    let failure = sim.check_state().expect("NaN must be caught");
    assert_eq!(failure.particle, sim.particles.id[victim]);
    assert!(failure.quantity.contains("velocity"), "{}", failure.quantity);
}
