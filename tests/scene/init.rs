//! Initial lattices (src/scene/init.rs, docs/model.md §23): the density a
//! square lattice gives under the short kernel.

use dropmpi::kernel::KernelShape;
use dropmpi::scene::init::lattice_density;

#[test]
fn lattice_density_matches_spec() {
    let s = 0.8;
    let rho = lattice_density(2, s, 2.5, 1.0, KernelShape::Lucy);
    let target = 1.0024;
    println!(
        "lattice density s = 0.8, h = 2.5: rho s^2 = {:.7} (spec 1.0024), rho = {rho:.6}",
        rho * s * s
    );
    assert!(
        (rho * s * s - target).abs() < 1e-4,
        "rho s^2 = {:.7}, spec 1.0024 within 1e-4",
        rho * s * s
    );
    // Mass scales the sum linearly.
    let rho2 = lattice_density(2, s, 2.5, 2.0, KernelShape::Lucy);
    assert!(
        (rho2 - 2.0 * rho).abs() <= 1e-14 * rho2,
        "mass 2 gives {rho2}, expected {}",
        2.0 * rho
    );
}
