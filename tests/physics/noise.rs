//! Pair noise (src/physics/pair_noise.rs, docs/model.md §11): the counter-based
//! numbers are symmetric in the pair and have zero mean and unit variance,
//! the pair force is antisymmetric bit for bit, and momentum stays conserved
//! to round-off through the solver's steps with noise on.

use dropmpi::domain::Domain;
use dropmpi::particles::{Kind, Particles};
use dropmpi::physics::pair_noise::PairNoise;
use nalgebra::SVector;

use crate::support::{solver, Lcg};
use crate::{physics_2d, total_force, total_momentum};

const NOISE: PairNoise = PairNoise {
    temperature: 0.02,
    friction: 0.1,
    seed: 7,
};

#[test]
fn pair_numbers_are_symmetric_with_zero_mean_and_unit_variance() {
    let n = 1_000_000u64;
    let (mut sum, mut sum2, mut lag) = (0.0, 0.0, 0.0);
    let mut previous = 0.0;
    for k in 0..n {
        // Neighbouring counters: consecutive ids, steps and pairs.
        let (step, a, b) = (k / 1000, k % 1000, k % 1000 + 1 + k % 7);
        let xi = NOISE.pair_random(step, a, b);
        assert_eq!(
            xi.to_bits(),
            NOISE.pair_random(step, b, a).to_bits(),
            "xi({a}, {b}) != xi({b}, {a})"
        );
        assert!(xi.abs() <= 3f64.sqrt());
        sum += xi;
        sum2 += xi * xi;
        lag += xi * previous;
        previous = xi;
    }
    let nf = n as f64;
    let (mean, var, corr) = (sum / nf, sum2 / nf - (sum / nf).powi(2), lag / nf);
    println!("{n} numbers: mean {mean:.2e}, variance {var:.5}, lag-1 correlation {corr:.2e}");
    // Standard errors: 1/sqrt(n) = 1e-3 for the mean and the correlation,
    // sqrt(0.8/n) = 9e-4 for the variance of a uniform variable; 5 of them.
    assert!(mean.abs() < 5e-3, "mean {mean}");
    assert!((var - 1.0).abs() < 5e-3, "variance {var}");
    assert!(corr.abs() < 5e-3, "lag-1 correlation {corr}");
    // Another seed gives other numbers.
    let other = PairNoise { seed: 8, ..NOISE };
    assert_ne!(
        NOISE.pair_random(3, 1, 2).to_bits(),
        other.pair_random(3, 1, 2).to_bits()
    );
}

#[test]
fn pair_force_is_antisymmetric_bit_for_bit() {
    let mut rng = Lcg::new(5);
    let h = 2.5;
    let scale = NOISE.amplitude() / 0.01f64.sqrt();
    for _ in 0..1000 {
        let x_ij = rng.vector::<2>(-1.7, 1.7);
        let v_ij = rng.vector::<2>(-0.5, 0.5);
        let r = x_ij.norm();
        let xi = NOISE.pair_random(11, 4, 9);
        let f_ij = NOISE.pair_force(h, scale, xi, &x_ij, &v_ij, r);
        let f_ji = NOISE.pair_force(h, scale, xi, &(-x_ij), &(-v_ij), (-x_ij).norm());
        assert_eq!(f_ij, -f_ji, "F_ij = {f_ij:?}, F_ji = {f_ji:?}");
    }
}

#[test]
fn momentum_conserved_with_pair_noise() {
    let mut rng = Lcg::new(23);
    let mut p = Particles::<2>::default();
    let s = 0.8;
    for id in 0..144u64 {
        let (kx, ky) = ((id % 12) as f64, (id / 12) as f64);
        let x = SVector::<f64, 2>::new(kx * s, ky * s) + rng.vector::<2>(-0.1, 0.1);
        p.push(id, Kind::Fluid, 0, 1.0, x, rng.vector::<2>(-0.1, 0.1), 0.0);
    }
    let mut physics = physics_2d(true, None, Some(1.0), true, Some(0.4));
    physics.pair_noise = Some(NOISE);
    let domain = Domain::serial();
    let lo = SVector::<f64, 2>::repeat(-50.0);
    let hi = SVector::<f64, 2>::repeat(60.0);
    let mut sim = solver::simulation(physics, p, &domain, lo, hi, 0.01);
    let (p0, p0_abs) = total_momentum(&sim.particles);
    let mut worst = 0.0f64;
    for _ in 0..100 {
        sim.step();
        let (pk, _) = total_momentum(&sim.particles);
        worst = worst.max((pk - p0).norm());
        let (f, f_abs) = total_force(&sim.particles);
        assert!(f.norm() <= 1e-12 * f_abs, "sum m a = {f:?} against sum |m a| = {f_abs}");
    }
    println!("momentum drift with noise over 100 steps: worst {worst:.3e} against sum |m v| = {p0_abs:.4}");
    assert!(worst <= 1e-12 * p0_abs, "momentum changed by {worst:e}");
}
