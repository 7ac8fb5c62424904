//! dropmpi: a distributed-memory van der Waals SPH solver for droplets
//! (Bai et al. 2015; Nugent & Posch 2000). See docs/model.md for every
//! equation and the file that computes it.

// Checks such as `!(rho < limit)` are written negated on purpose: they are
// also true for NaN, which must fail them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analysis;
pub mod diagnostics;
pub mod domain;
pub mod exact_sum;
pub mod integrate;
pub mod io;
pub mod kernel;
pub mod neighbors;
pub mod particles;
pub mod physics;
pub mod run;
pub mod scaling;
pub mod scene;
pub mod setup;
pub mod signals;
pub mod threads;

/// Helpers of the unit tests inside the crate.
#[cfg(test)]
pub(crate) mod test_support {
    /// Uniform numbers in [lo, hi) from a xorshift64 generator with `seed` (not 0).
    pub fn uniform(seed: u64) -> impl FnMut(f64, f64) -> f64 {
        let mut state = seed;
        move |lo, hi| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            lo + (hi - lo) * (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }
}
