//! The physics room (src/physics/, src/kernel.rs, src/neighbors.rs,
//! src/integrate.rs, src/diagnostics.rs), against docs/model.md: kernel
//! normalisation, EOS numbers, neighbour search, pair antisymmetry, the
//! integrator's kick, drift and step limits, the diagnostics' sums,
//! momentum and energy conservation through the solver's step, and what
//! particle shifting moves and does not conserve.
//!
//! Every test prints the number it checks (run with `--nocapture` to see them).

#[path = "../support/mod.rs"]
mod support;

mod conservation;
mod diagnostics;
mod eos;
mod integrate;
mod kernel;
mod neighbours;
mod noise;
mod pairs;
mod shifting;
mod wall;

use dropmpi::kernel::Kernel;
use dropmpi::particles::Particles;
use dropmpi::physics::anti_clumping::AntiClumping;
use dropmpi::physics::artificial_viscosity::ArtificialViscosity;
use dropmpi::physics::attraction::Attraction;
use dropmpi::physics::core::HooverCore;
use dropmpi::physics::eos::VdwEos;
use dropmpi::physics::thermostat::Thermostat;
use dropmpi::physics::viscosity::Viscosity;
use dropmpi::physics::{CaloricDensity, Physics};
use nalgebra::SVector;

/// The paper's material (a = 2, b = 0.5, k = 1) and short kernel h = 2.5,
/// with no effect at all: tests switch on the ones they need.
fn bare_physics<const D: usize>() -> Physics<D> {
    Physics {
        eos: VdwEos {
            a: 2.0,
            b: 0.5,
            k: 1.0,
            continued_above: None,
        },
        heat_capacity: D as f64 / 2.0,
        short: Kernel::lucy(2.5),
        long: None,
        caloric_density: CaloricDensity::Short,
        attraction: None,
        viscosity: None,
        artificial_viscosity: None,
        anti_clumping: None,
        wall: None,
        gravity: None,
        conduction: None,
        thermostat: None,
        pair_noise: None,
        shifting: None,
    }
}

/// Storage-order permutation of a particle set: new slot k holds old particle perm[k].
fn permuted<const D: usize>(p: &Particles<D>, perm: &[usize]) -> Particles<D> {
    let mut q = Particles::<D>::default();
    for &k in perm {
        q.push(
            p.id[k],
            p.kind[k],
            p.origin[k],
            p.mass[k],
            p.position[k],
            p.velocity[k],
            p.internal_energy[k],
        );
    }
    q
}

/// The paper's material (a = 2, b = 0.5, k = 1), h = 2.5, H = 5, with the
/// given optional effects; no wall, no gravity, no conduction.
fn physics_2d(
    attraction: bool,
    viscosity: Option<(f64, f64)>,
    beta: Option<f64>,
    anti_clumping: bool,
    thermostat: Option<f64>,
) -> Physics<2> {
    Physics {
        long: attraction.then(|| Kernel::lucy(5.0)),
        attraction: attraction.then_some(Attraction { a: 2.0 }),
        viscosity: viscosity.map(|(shear, bulk)| Viscosity { shear, bulk }),
        artificial_viscosity: beta.map(|beta| ArtificialViscosity { beta }),
        anti_clumping: anti_clumping.then_some(AntiClumping {
            core: HooverCore {
                strength: 1.5,
                range: 0.7,
            },
        }),
        thermostat: thermostat.map(|temperature| Thermostat { temperature }),
        ..bare_physics()
    }
}

/// Sum over fluid particles of m * field, and the sum of its magnitudes
/// (the scale against which round-off is judged).
fn mass_weighted_sum<const D: usize>(p: &Particles<D>, field: &[SVector<f64, D>]) -> (SVector<f64, D>, f64) {
    let mut sum = SVector::<f64, D>::zeros();
    let mut abs = 0.0;
    for (i, value) in field.iter().enumerate().take(p.n_owned) {
        if p.is_fluid(i) {
            let term = value * p.mass[i];
            sum += term;
            abs += term.norm();
        }
    }
    (sum, abs)
}

fn total_momentum<const D: usize>(p: &Particles<D>) -> (SVector<f64, D>, f64) {
    mass_weighted_sum(p, &p.velocity)
}

fn total_force<const D: usize>(p: &Particles<D>) -> (SVector<f64, D>, f64) {
    mass_weighted_sum(p, &p.acceleration)
}
