//! Pair noise: a momentum-conserving thermostat of the particles' own motion
//! (docs/model.md §11; smoothed dissipative particle dynamics, Espanol &
//! Revenga 2003, in its DPD form, Groot & Warren 1997). Scene section
//! `[pair_noise]`.
//!
//! Summation-density SPH at rest has no particle thermal motion and freezes
//! into a hexagonal crystal (Hoover 1998). A weak kinetic temperature T_n of
//! the particles, far below the model's T, lets the particle arrangement
//! melt while the continuum stays at T. Every short pair (r < h) gets a
//! friction and a random force along e_ij = x_ij / r:
//!
//!   F_ij = [ -gamma w(r)^2 (e_ij . v_ij) + sigma w(r) xi_ij / sqrt(dt) ] e_ij,
//!   w(r) = 1 - r/h,  sigma^2 = 2 gamma k T_n      (fluctuation-dissipation)
//!
//! and dv_i/dt += F_ij / m_i. F_ji = -F_ij bit for bit, so momentum is
//! conserved exactly and angular momentum too (central forces). The energy
//! is not: it is a thermostat, which is why it needs isothermal mode.
//!
//! xi_ij has zero mean and unit variance and is the same number for the pair
//! seen from i and from j: it comes from a counter-based generator keyed by
//! (seed, step, the smaller id, the larger id), so no state is stored, a
//! restart continues the same sequence and every rank count gives the same
//! bits. `step` is the index of the state whose forces are evaluated.

use nalgebra::SVector;

/// Scene section `[pair_noise]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairNoise {
    /// Kinetic temperature k T_n of the particle motion that the noise keeps.
    pub temperature: f64,
    /// Friction gamma.
    pub friction: f64,
    /// Seed of the generator.
    pub seed: u64,
}

/// The clock of one force evaluation: the noise's key and its time step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseClock {
    /// Index of the state whose forces are evaluated (the step count after
    /// the step that is being taken).
    pub step: u64,
    /// The step length the kick uses.
    pub dt: f64,
}

impl PairNoise {
    pub const NAME: &'static str = "pair_noise";

    /// sigma = sqrt(2 gamma k T_n).
    pub fn amplitude(&self) -> f64 {
        (2.0 * self.friction * self.temperature).sqrt()
    }

    /// The random-force factor of one evaluation, sigma / sqrt(dt).
    pub fn random_scale(&self, clock: NoiseClock) -> f64 {
        self.amplitude() / clock.dt.sqrt()
    }

    /// The pair force F_ij on i for a pair at r = |x_ij| < h, with
    /// `random_scale` = sigma / sqrt(dt) and xi_ij from `pair_random`.
    /// Written as x_ij times a scalar that is the same from i and from j
    /// (x_ij . v_ij = x_ji . v_ji), so F_ji = -F_ij exactly.
    #[inline]
    pub fn pair_force<const D: usize>(
        &self,
        h: f64,
        random_scale: f64,
        xi: f64,
        x_ij: &SVector<f64, D>,
        v_ij: &SVector<f64, D>,
        r: f64,
    ) -> SVector<f64, D> {
        if r <= 0.0 {
            return SVector::zeros();
        }
        let w = 1.0 - r / h;
        let inv_r = 1.0 / r;
        let approach = x_ij.dot(v_ij) * inv_r;
        let magnitude = random_scale * w * xi - self.friction * w * w * approach;
        x_ij * (magnitude * inv_r)
    }

    /// xi_ij of the pair (id_i, id_j) at `step`: uniform on [-sqrt 3, sqrt 3]
    /// (zero mean, unit variance), symmetric in the two ids.
    #[inline]
    pub fn pair_random(&self, step: u64, id_i: u64, id_j: u64) -> f64 {
        let (lo, hi) = if id_i < id_j { (id_i, id_j) } else { (id_j, id_i) };
        let bits = counter_hash(self.seed, step, lo, hi);
        // The top 53 bits as a number in [0, 1).
        let unit = (bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        3f64.sqrt() * (2.0 * unit - 1.0)
    }
}

/// A counter-based generator: 64 random bits from four 64-bit words, by
/// chained rounds of the splitmix64 finaliser (Steele, Lea & Flood 2014),
/// whose avalanche makes neighbouring counters independent.
#[inline]
pub fn counter_hash(seed: u64, step: u64, a: u64, b: u64) -> u64 {
    let mut x = mix(seed ^ 0x9e37_79b9_7f4a_7c15);
    x = mix(x ^ step);
    x = mix(x ^ a);
    mix(x ^ b.rotate_left(32))
}

#[inline]
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
