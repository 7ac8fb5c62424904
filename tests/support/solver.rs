//! Every use the tests make of `dropmpi::run` is in this file (issue 12
//! moves these items to src/run/, src/setup/ and `Physics::from_scene`):
//! when they move, this is the file to change. Tests call what is here,
//! and the fields and methods of the `Simulation` it returns.

use dropmpi::domain::Domain;
use dropmpi::particles::Particles;
use dropmpi::physics::Physics;
use dropmpi::scene::schema::Scene;
use dropmpi::scene::validate::Setup;
use dropmpi::scene::SceneError;
use nalgebra::SVector;
use std::path::Path;

#[allow(unused_imports)]
pub use dropmpi::run::{RunError, RunSummary, Simulation, CONTACT_SPEED_LIMITS};

/// The physics pipeline of a scene.
pub fn physics<const D: usize>(scene: &Scene, rho_liquid: f64) -> Physics<D> {
    dropmpi::run::build_physics::<D>(scene, rho_liquid)
}

/// The initial particles of a scene: drops (relaxed and placed), then wall.
pub fn initial_particles<const D: usize>(
    setup: &Setup,
    physics: &Physics<D>,
    domain: &Domain,
) -> Result<Particles<D>, SceneError> {
    dropmpi::run::initial_particles::<D>(setup, physics, domain)
}

/// A simulation in the box [lo, hi] with no wall, a fixed step `dt` (CFL
/// 0.25, no upper bound), rebuilding its lists every step; its forces are
/// evaluated.
pub fn simulation<const D: usize>(
    physics: Physics<D>,
    particles: Particles<D>,
    domain: &Domain,
    lo: SVector<f64, D>,
    hi: SVector<f64, D>,
    dt: f64,
) -> Simulation<'_, D> {
    Simulation::new(
        physics,
        particles,
        domain,
        lo,
        hi,
        None,
        dt,
        0.25,
        false,
        f64::INFINITY,
        dropmpi::run::Layout::plain(),
    )
}

/// The measured contact-speed limit at drop diameter `d` (reduced speed).
pub fn contact_speed_limit(d: f64) -> f64 {
    dropmpi::run::contact_speed_limit(d)
}

/// `dropmpi check`: the initial-state checks without relaxation; Ok is the summary.
pub fn check_initial_state(setup: &Setup) -> Result<String, SceneError> {
    dropmpi::run::check_initial_state(setup)
}

/// Run a validated scene in-process.
pub fn run_scene(
    setup: &Setup,
    domain: &Domain,
    output_dir: &Path,
    restart: Option<&Path>,
) -> Result<RunSummary, RunError> {
    dropmpi::run::run_scene(setup, domain, output_dir, restart)
}
