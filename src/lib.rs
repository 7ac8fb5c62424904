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
pub mod scene;
pub mod setup;
pub mod signals;
pub mod threads;
