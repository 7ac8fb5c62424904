//! The domain: the only code that talks MPI. It owns the decomposition (which
//! rank holds which particles), global reductions, and the communicator that
//! parallel HDF5 uses. The physics never sees it.
//!
//! Decomposition now: one slab. Every particle starts on rank 0 and ranks
//! 1..n are empty (legal in the design) but take part in every collective
//! call: reductions, parallel HDF5, the stop decision. The slab split,
//! migration and halo exchange of width H come with the distributed-memory
//! issue and slot in at `migrate` and `exchange_halo`.

use crate::exact_sum::ExactSum;
use mpi::collective::SystemOperation;
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::traits::*;

/// The process group a run lives in.
pub struct Domain {
    world: Option<SimpleCommunicator>,
    pub rank: i32,
    pub size: i32,
}

impl Domain {
    /// A domain over an MPI communicator (the normal run).
    pub fn new(world: SimpleCommunicator) -> Self {
        let (rank, size) = (world.rank(), world.size());
        Self {
            world: Some(world),
            rank,
            size,
        }
    }

    /// A single process without MPI (unit tests, relaxation inside tests).
    pub fn serial() -> Self {
        Self {
            world: None,
            rank: 0,
            size: 1,
        }
    }

    pub fn is_root(&self) -> bool {
        self.rank == 0
    }

    /// The communicator, for parallel HDF5 (None in a serial domain).
    pub fn communicator(&self) -> Option<&SimpleCommunicator> {
        self.world.as_ref()
    }

    /// Does this rank own the initial particles? (One slab: rank 0 owns all.)
    pub fn owns_initial_particles(&self) -> bool {
        self.rank == 0
    }

    fn reduce_f64(&self, local: f64, op: SystemOperation) -> f64 {
        match &self.world {
            None => local,
            Some(w) => {
                let mut out = 0.0f64;
                w.all_reduce_into(&local, &mut out, op);
                out
            }
        }
    }

    /// Global minimum (exact: min is order independent).
    pub fn global_min(&self, local: f64) -> f64 {
        self.reduce_f64(local, SystemOperation::min())
    }

    /// Global maximum (exact).
    pub fn global_max(&self, local: f64) -> f64 {
        self.reduce_f64(local, SystemOperation::max())
    }

    /// Global integer sum (exact).
    pub fn global_sum_u64(&self, local: u64) -> u64 {
        match &self.world {
            None => local,
            Some(w) => {
                let mut out = 0u64;
                w.all_reduce_into(&local, &mut out, SystemOperation::sum());
                out
            }
        }
    }

    /// Exact global sum of per-rank exact partial sums: the limbs are integers,
    /// so their MPI sum is exact and independent of the rank count and order.
    pub fn global_exact_sum(&self, local: &ExactSum) -> f64 {
        match &self.world {
            None => local.value(),
            Some(w) => {
                let (limbs, non_finite) = local.to_parts();
                let mut total = vec![0i64; limbs.len()];
                w.all_reduce_into(&limbs[..], &mut total[..], SystemOperation::sum());
                let any_non_finite = self.any(non_finite);
                ExactSum::from_parts(&total, any_non_finite).value()
            }
        }
    }

    /// Rows before this rank's in files ordered by global id: the owned counts
    /// of lower ranks (with one slab, 0 on rank 0).
    pub fn row_offset(&self, n_owned: u64) -> u64 {
        match &self.world {
            None => 0,
            Some(w) => {
                let mut counts = vec![0u64; self.size as usize];
                w.all_gather_into(&n_owned, &mut counts[..]);
                counts[..self.rank as usize].iter().sum()
            }
        }
    }

    /// Did any rank raise the flag? Used so that every rank stops together.
    pub fn any(&self, flag: bool) -> bool {
        self.global_max(if flag { 1.0 } else { 0.0 }) > 0.0
    }

    /// Move particles that crossed a slab face to their new owner. With one
    /// slab nothing crosses.
    pub fn migrate(&self) {}

    /// Copy particles within the halo width of a slab face to the neighbour
    /// slabs as ghosts. With one slab there are no ghosts.
    pub fn exchange_halo(&self) {}

    /// End the whole job after a failure on this rank alone (never a hang).
    pub fn abort(&self, code: i32) -> ! {
        match &self.world {
            Some(w) if self.size > 1 => w.abort(code),
            _ => std::process::exit(code),
        }
    }
}
