//! The domain room (src/domain/, src/exact_sum.rs): slab geometry and the
//! writers' id blocks (`slabs`), the halo plan (`halo`), the serial domain
//! (`serial`) and the exact sums behind every global reduction
//! (`exact_sum`). All without MPI: the parallel contract itself is
//! tests/parallel.

#[path = "../support/mod.rs"]
mod support;

mod exact_sum;
mod halo;
mod serial;
mod slabs;
