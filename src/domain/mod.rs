//! The domain: the only code that talks MPI. It owns the decomposition (which
//! rank holds which particles), global reductions, and the communicator that
//! parallel HDF5 uses. The physics never sees it.
//!
//! The decomposition is a set of slabs along one axis (`slabs.rs`), or
//! columns of slabs on two axes (`grid.rs`); owned particles migrate to the
//! rank of their box and ghosts within the halo width come from every rank
//! whose box is that close (`exchange.rs`). A serial domain (no
//! communicator) is one box and never exchanges.

pub mod exchange;
pub mod grid;
pub mod slabs;

use crate::exact_sum::ExactSum;
use mpi::collective::SystemOperation;
use mpi::datatype::{Partition, PartitionMut};
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::traits::*;
use mpi::Count;

/// Offsets of consecutive runs of these lengths (MPI "displacements").
fn displacements(counts: &[Count]) -> Vec<Count> {
    counts
        .iter()
        .scan(0 as Count, |acc, &c| {
            let d = *acc;
            *acc += c;
            Some(d)
        })
        .collect()
}

/// The tag of `exchange_with_partners`' messages. Every rank makes its
/// exchanges in the same sequence and MPI keeps messages of one source and
/// tag in order, so one tag serves them all.
const PARTNER_TAG: mpi::Tag = 17;
/// The tag of `in_rank_order`'s chain.
const CHAIN_TAG: mpi::Tag = 18;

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

    /// Element-wise global maximum of a few values (exact), in one reduction.
    pub fn global_max_array<const N: usize>(&self, local: [f64; N]) -> [f64; N] {
        match &self.world {
            None => local,
            Some(w) => {
                let mut out = [0.0f64; N];
                w.all_reduce_into(&local[..], &mut out[..], SystemOperation::max());
                out
            }
        }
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

    /// Element-wise global sum of integer vectors (exact).
    pub fn global_sum_u64_vec(&self, local: &[u64]) -> Vec<u64> {
        match &self.world {
            None => local.to_vec(),
            Some(w) => {
                let mut out = vec![0u64; local.len()];
                w.all_reduce_into(local, &mut out[..], SystemOperation::sum());
                out
            }
        }
    }

    /// One value from every rank, in rank order.
    pub fn all_gather_u64(&self, local: u64) -> Vec<u64> {
        match &self.world {
            None => vec![local],
            Some(w) => {
                let mut out = vec![0u64; self.size as usize];
                w.all_gather_into(&local, &mut out[..]);
                out
            }
        }
    }

    /// Every rank's values, concatenated in rank order, on every rank.
    pub fn all_gather_f64(&self, local: &[f64]) -> Vec<f64> {
        let Some(w) = &self.world else {
            return local.to_vec();
        };
        let counts: Vec<Count> = self
            .all_gather_u64(local.len() as u64)
            .iter()
            .map(|&c| c as Count)
            .collect();
        let displs = displacements(&counts);
        let mut all = vec![0.0f64; counts.iter().map(|&c| c as usize).sum()];
        {
            let mut recv = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
            w.all_gather_varcount_into(local, &mut recv);
        }
        all
    }

    /// All-to-all of f64 runs: `out[r]` goes to rank r (the entry for this
    /// rank must be empty). Returns what arrived, concatenated in source-rank
    /// order, with the count from each source. `expected` skips the count
    /// exchange when the receiver already knows the counts (halo plans).
    pub fn exchange_with_counts(&self, out: &[Vec<f64>], expected: Option<&[usize]>) -> (Vec<f64>, Vec<usize>) {
        let Some(w) = &self.world else {
            return (Vec::new(), vec![0]);
        };
        let size = self.size as usize;
        debug_assert_eq!(out.len(), size);
        let send_counts: Vec<Count> = out.iter().map(|o| o.len() as Count).collect();
        let recv_counts: Vec<Count> = match expected {
            Some(e) => e.iter().map(|&c| c as Count).collect(),
            None => {
                let mut r = vec![0 as Count; size];
                w.all_to_all_into(&send_counts[..], &mut r[..]);
                r
            }
        };
        let send_displs = displacements(&send_counts);
        let recv_displs = displacements(&recv_counts);
        let flat: Vec<f64> = out.concat();
        let mut arrived = vec![0.0f64; recv_counts.iter().map(|&c| c as usize).sum()];
        {
            let send = Partition::new(&flat[..], &send_counts[..], &send_displs[..]);
            let mut recv = PartitionMut::new(&mut arrived[..], &recv_counts[..], &recv_displs[..]);
            w.all_to_all_varcount_into(&send, &mut recv);
        }
        (arrived, recv_counts.iter().map(|&c| c as usize).collect())
    }

    /// `exchange_with_counts` with `partners` only: point-to-point messages
    /// (non-blocking sends, receives in ascending rank order) instead of an
    /// all-to-all over every rank. `partners` must ascend, exclude this rank,
    /// be symmetric (r lists this rank when this rank lists r) and cover every
    /// non-empty `out[r]`. What arrives is concatenated in source-rank order,
    /// as `exchange_with_counts` does, so both give the same values in the
    /// same order. A receiver without `expected` counts probes each message's
    /// size: no count exchange either way.
    pub fn exchange_with_partners(
        &self,
        partners: &[usize],
        out: &[Vec<f64>],
        expected: Option<&[usize]>,
    ) -> (Vec<f64>, Vec<usize>) {
        let Some(w) = &self.world else {
            return (Vec::new(), vec![0]);
        };
        debug_assert!(partners.windows(2).all(|p| p[0] < p[1]), "partners ascend");
        debug_assert!(
            (0..out.len()).all(|r| out[r].is_empty() || partners.contains(&r)),
            "every message goes to a partner"
        );
        let mut counts = vec![0usize; self.size as usize];
        let mut arrived = Vec::with_capacity(expected.map_or(0, |e| e.iter().sum()));
        mpi::request::scope(|scope| {
            let sends: Vec<_> = partners
                .iter()
                .map(|&r| {
                    w.process_at_rank(r as i32)
                        .immediate_send_with_tag(scope, &out[r][..], PARTNER_TAG)
                })
                .collect();
            for &r in partners {
                let source = w.process_at_rank(r as i32);
                match expected {
                    Some(e) => {
                        let start = arrived.len();
                        arrived.resize(start + e[r], 0.0);
                        source.receive_into_with_tag(&mut arrived[start..], PARTNER_TAG);
                        counts[r] = e[r];
                    }
                    None => {
                        let (values, _) = source.receive_vec_with_tag::<f64>(PARTNER_TAG);
                        counts[r] = values.len();
                        arrived.extend_from_slice(&values);
                    }
                }
            }
            for send in sends {
                send.wait();
            }
        });
        (arrived, counts)
    }

    /// `exchange_with_counts` without the counts.
    pub fn exchange(&self, out: &[Vec<f64>], expected: Option<&[usize]>) -> Vec<f64> {
        self.exchange_with_counts(out, expected).0
    }

    /// `step(carry)` on every rank in rank order, each rank starting from
    /// the previous rank's result (rank 0 from `first`); the last rank's
    /// result, on every rank. A sum over id blocks made this way adds its
    /// terms in the order one process would: the same bits on any rank
    /// count. `step` must keep the length. One message per rank in a chain:
    /// for the start-up, not for every step.
    pub fn in_rank_order(&self, first: Vec<f64>, step: impl FnOnce(&mut Vec<f64>)) -> Vec<f64> {
        let mut carry = first;
        let Some(w) = &self.world else {
            step(&mut carry);
            return carry;
        };
        let len = carry.len();
        if self.rank > 0 {
            w.process_at_rank(self.rank - 1)
                .receive_into_with_tag(&mut carry[..], CHAIN_TAG);
        }
        step(&mut carry);
        assert_eq!(carry.len(), len, "in_rank_order: the step keeps the length");
        if self.rank + 1 < self.size {
            w.process_at_rank(self.rank + 1).send_with_tag(&carry[..], CHAIN_TAG);
        }
        w.process_at_rank(self.size - 1).broadcast_into(&mut carry[..]);
        carry
    }

    /// `values` of rank `root`, on every rank.
    pub fn broadcast_f64(&self, root: usize, values: &mut [f64]) {
        if let Some(w) = &self.world {
            w.process_at_rank(root as i32).broadcast_into(values);
        }
    }

    /// Of the ranks that hold a (key, message), the message with the smallest
    /// key, on every rank (None when no rank holds one). Used so that a
    /// failure found on any rank is reported, the same, by all of them.
    pub fn first_message(&self, local: Option<(u64, String)>) -> Option<String> {
        let Some(w) = &self.world else {
            return local.map(|l| l.1);
        };
        let key = local.as_ref().map(|l| l.0).unwrap_or(u64::MAX);
        if !self.any(local.is_some()) {
            return None;
        }
        // Gathered and searched here rather than reduced with MPI_MIN: with
        // Debian's MPICH 4.0.2 (ch4:ucx) MPI_MIN over MPI_UINT64_T compares
        // as signed (u64::MAX "wins" as -1); see docs/parallel.md.
        let keys = self.all_gather_u64(key);
        let least = *keys.iter().min().expect("at least one rank");
        let speaker = keys.iter().position(|&k| k == least).expect("the least key is held") as i32;
        let mut bytes = if self.rank == speaker {
            local.map(|l| l.1.into_bytes()).unwrap_or_default()
        } else {
            Vec::new()
        };
        let mut len = bytes.len() as u64;
        let root = w.process_at_rank(speaker);
        root.broadcast_into(&mut len);
        bytes.resize(len as usize, 0);
        root.broadcast_into(&mut bytes[..]);
        Some(String::from_utf8_lossy(&bytes).into_owned())
    }

    /// Make a per-rank outcome collective: if any rank failed, every rank
    /// returns the failure of the lowest failing rank, so all stop together
    /// with the same message and nobody waits in a collective call.
    pub fn agree(&self, local: Result<(), String>) -> Result<(), String> {
        let keyed = local
            .err()
            .map(|m| (self.rank as u64, format!("rank {}: {m}", self.rank)));
        match self.first_message(keyed) {
            None => Ok(()),
            Some(m) => Err(m),
        }
    }

    /// A per-rank result made collective without a rank prefix: if any rank
    /// failed, every rank returns the error of the lowest failing rank (in a
    /// serial domain: the error itself).
    pub fn first_error<T>(&self, local: Result<T, String>) -> Result<T, String> {
        let keyed = local.as_ref().err().map(|m| (self.rank as u64, m.clone()));
        match (self.first_message(keyed), local) {
            (None, Ok(v)) => Ok(v),
            (Some(m), _) => Err(m),
            (None, Err(m)) => Err(m),
        }
    }

    /// End the whole job after a failure on this rank alone (never a hang):
    /// the last resort when the other ranks cannot be told.
    pub fn abort(&self, code: i32) -> ! {
        match &self.world {
            Some(w) if self.size > 1 => w.abort(code),
            _ => std::process::exit(code),
        }
    }
}
