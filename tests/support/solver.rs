//! Every use the tests make of the driver's and the set-up's items
//! (`dropmpi::run`, `dropmpi::setup`, `Physics::from_scene`) is in this
//! file: when they move, this is the file to change. Tests call what is
//! here, and the fields and methods of the `Simulation` it returns.

use dropmpi::domain::Domain;
use dropmpi::particles::Particles;
use dropmpi::physics::Physics;
use dropmpi::run::simulation::{Layout, Limits, TimeControl};
use dropmpi::scene::schema::Scene;
use dropmpi::scene::validate::Setup;
use dropmpi::scene::SceneError;
use dropmpi::setup::bounds::Bounds;
use nalgebra::SVector;
use std::path::Path;

#[allow(unused_imports)]
pub use dropmpi::run::simulation::Simulation;
#[allow(unused_imports)]
pub use dropmpi::run::{RunError, RunSummary};

/// The physics pipeline of a scene.
pub fn physics<const D: usize>(scene: &Scene, rho_liquid: f64) -> Physics<D> {
    Physics::<D>::from_scene(scene, rho_liquid)
}

/// The initial particles of a scene: drops (relaxed and placed), then wall.
pub fn initial_particles<const D: usize>(
    setup: &Setup,
    physics: &Physics<D>,
    domain: &Domain,
) -> Result<Particles<D>, SceneError> {
    dropmpi::setup::initial_particles::<D>(setup, physics, domain)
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
    let limits = Limits {
        bounds: Bounds::new(lo, hi),
        exclude_escaped: false,
        wall: None,
        density_limit: 0.99,
    };
    Simulation::new(
        physics,
        particles,
        domain,
        limits,
        TimeControl::fixed(dt),
        Layout::plain(),
    )
}

/// The measured contact-speed limit at drop diameter `d` (reduced speed).
pub fn contact_speed_limit(d: f64) -> f64 {
    dropmpi::setup::contact_speed::contact_speed_limit(d)
}

/// The measured contact-speed table: (D, reduced speed U) rows.
pub fn contact_speed_limits() -> &'static [(f64, f64)] {
    dropmpi::setup::contact_speed::contact_speed_limits()
}

/// `dropmpi check`: the initial-state checks without relaxation; Ok is the summary.
pub fn check_initial_state(setup: &Setup) -> Result<String, SceneError> {
    dropmpi::setup::check_initial_state(setup)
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
