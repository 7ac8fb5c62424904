//! Time per step from the loads per rank and costs measured on this machine
//! (scripts/scaling.sh measures them; docs/scaling.md states how):
//!
//!   compute(r) = (c_work * work(r) + c_pair * terms(r) * (1 + x_T))
//!                * (f + (1 - f) * lambda_T / T) + c_rest * owned(r)
//!   comm(r)    = exchanges * latency * partners(r) + c_byte * bytes(r)
//!   step       = max_r compute(r) + max_r comm(r) + collectives * latency_reduce * log2 P
//!
//! with work the list entries every pass but the attraction visits (1 per
//! particle plus its entries), terms the attraction's pair terms (each pair
//! of a rank's own particles once, each pair with a ghost once:
//! `RankLoad::attraction_terms`), x_T the share of extra terms when T
//! threads cut the rank into blocks (a pair across two blocks is computed
//! by both: `decompose::block_cross_share`),
//! f the part of the busy time (search and passes) that threads do not
//! share, measured from 1 against 2 threads and extended to T threads as
//! Amdahl's law; lambda_T the imbalance of the rank's thread blocks
//! (`RowBlocks`); c_rest the per-particle time of the unthreaded rest of a
//! step (integration, the state checks). Every exchange and the end-of-step
//! reduction wait for the slowest rank, and the code overlaps no
//! communication with computing, so the maxima add. The efficiency is the
//! one-core time of the same particles (no ghosts, no communication) over
//! cores x step.

use super::decompose::RankLoad;
use serde::{Deserialize, Serialize};

/// Costs measured on this machine (`scripts/scaling.sh` writes them).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Costs {
    /// Busy seconds (neighbour search and passes) but the attraction's per
    /// unit of work (one list entry, or the 1 of a particle), on one thread.
    pub seconds_per_work: f64,
    /// The attraction's seconds per pair term (`PairOncePlan::pair_terms`),
    /// on one thread. 0 in costs measured before it was timed apart: their
    /// `seconds_per_work` holds it.
    #[serde(default)]
    pub seconds_per_attraction_term: f64,
    /// The part of the busy time that threads do not share.
    pub busy_serial_fraction: f64,
    /// Seconds per owned particle per step of the rest of a step (not threaded).
    pub seconds_per_particle: f64,
    /// Seconds per message of a halo exchange (a two-rank exchange of one value).
    pub latency: f64,
    /// Seconds per byte a rank receives in a halo exchange while it sends as many.
    pub seconds_per_byte: f64,
    /// Seconds per stage of a small collective (a two-rank reduction).
    pub reduction_latency: f64,
    /// Neighbour-list rebuilds per step.
    pub rebuilds_per_step: f64,
    /// A loss of the threads' speed per doubling of their count beyond
    /// Amdahl's law (memory bandwidth shared on a many-core node): not
    /// measurable on 2 cores, 0 unless a sensitivity case sets it.
    #[serde(default)]
    pub thread_loss_per_doubling: f64,
}

impl Costs {
    /// The same costs with the per-byte cost times `k` (a slower interconnect).
    pub fn bytes_times(self, k: f64) -> Self {
        Self {
            seconds_per_byte: self.seconds_per_byte * k,
            ..self
        }
    }

    /// The same costs with threads losing `loss` of their speed per doubling.
    pub fn threads_losing(self, loss: f64) -> Self {
        Self {
            thread_loss_per_doubling: loss,
            ..self
        }
    }

    /// The same costs with both latencies times `k`.
    pub fn latency_times(self, k: f64) -> Self {
        Self {
            latency: self.latency * k,
            reduction_latency: self.reduction_latency * k,
            ..self
        }
    }
}

/// What one step sends, per ghost, and how many messages it takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Traffic {
    /// f64 values per ghost per step.
    pub values_per_ghost: f64,
    /// Halo exchanges (all-to-all-v with data) per step.
    pub exchanges: f64,
    /// Small collectives per step (each log2 P stages).
    pub collectives: f64,
}

impl Traffic {
    /// The solver's traffic (`domain/exchange.rs`, `run/simulation.rs`):
    /// every step updates the ghosts' positions and velocities (2D values,
    /// `update_halo`), then sends the fields pass 1 declares (`declared[0]`
    /// values per ghost) and those of pass 2 (`declared[1]`, none without
    /// conduction). A rebuild step sends the ghost record instead of the
    /// update (3 + 2D values: id, kind, mass, x, v: `build_halo`), after
    /// a migration (one more exchange, of the few particles that changed
    /// slab, not counted in bytes); migration and halo each trade their
    /// counts first (a small all-to-all). One reduction closes every step;
    /// a rebalance (every `rebalance_every` steps) adds an all-gather and a
    /// reduction of the histogram.
    pub fn of_solver(dimension: usize, declared: [usize; 2], rebuilds_per_step: f64, rebalance_every: u64) -> Self {
        let d = dimension as f64;
        let f = rebuilds_per_step.clamp(0.0, 1.0);
        let rebalance = if rebalance_every > 0 {
            2.0 / rebalance_every as f64
        } else {
            0.0
        };
        Self {
            values_per_ghost: (1.0 - f) * 2.0 * d + f * (3.0 + 2.0 * d) + (declared[0] + declared[1]) as f64,
            exchanges: 1.0 + f + declared.iter().filter(|&&v| v > 0).count() as f64,
            collectives: 1.0 + 2.0 * f + rebalance,
        }
    }

    pub fn bytes_per_ghost(&self) -> f64 {
        8.0 * self.values_per_ghost
    }
}

/// The predicted step of one decomposition and thread count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// The slowest rank's computing.
    pub compute: f64,
    /// The slowest rank's exchanges and the collectives.
    pub communication: f64,
    pub step: f64,
    /// The same particles on one core.
    pub serial: f64,
    pub efficiency: f64,
}

/// The prediction for `loads` on `threads` threads per rank whose blocks
/// are `thread_imbalance` out of balance (`decompose::thread_imbalance`)
/// and add `block_cross` of a rank's attraction terms
/// (`decompose::block_cross_share`; 0 on one thread).
pub fn predict(
    costs: &Costs,
    traffic: &Traffic,
    loads: &[RankLoad],
    threads: usize,
    thread_imbalance: f64,
    block_cross: f64,
) -> Prediction {
    let f = costs.busy_serial_fraction.clamp(0.0, 1.0);
    let threads = threads.max(1);
    let doublings = (threads as f64).log2();
    let thread_factor = (f + (1.0 - f) * thread_imbalance / threads as f64)
        / (1.0 - costs.thread_loss_per_doubling.clamp(0.0, 0.9)).powf(doublings);
    let busy_of =
        |r: &RankLoad, terms: f64| costs.seconds_per_work * r.work as f64 + costs.seconds_per_attraction_term * terms;
    let compute = loads
        .iter()
        .map(|r| {
            busy_of(r, r.attraction_terms() * (1.0 + block_cross)) * thread_factor
                + costs.seconds_per_particle * r.owned as f64
        })
        .fold(0.0, f64::max);
    // One core: no ghosts and one block, every pair once.
    let serial: f64 = loads
        .iter()
        .map(|r| busy_of(r, r.entries as f64 / 2.0) + costs.seconds_per_particle * r.owned as f64)
        .sum();
    let ranks = loads.len();
    // One rank never exchanges (a serial domain returns early).
    let communication = if ranks <= 1 {
        0.0
    } else {
        let exchanges = loads
            .iter()
            .map(|r| {
                let partners = r.partners_in.max(r.partners_out).max(1) as f64;
                let ghosts = r.ghosts_in.max(r.ghosts_out) as f64;
                traffic.exchanges * costs.latency * partners
                    + costs.seconds_per_byte * traffic.bytes_per_ghost() * ghosts
            })
            .fold(0.0, f64::max);
        let stages = (ranks as f64).log2().ceil();
        exchanges + traffic.collectives * costs.reduction_latency * stages
    };
    let step = compute + communication;
    Prediction {
        compute,
        communication,
        step,
        serial,
        efficiency: serial / ((ranks * threads) as f64 * step),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn costs() -> Costs {
        Costs {
            seconds_per_work: 1e-8,
            seconds_per_attraction_term: 0.0,
            busy_serial_fraction: 0.0,
            seconds_per_particle: 1e-7,
            latency: 1e-5,
            seconds_per_byte: 1e-9,
            reduction_latency: 2e-5,
            rebuilds_per_step: 0.0,
            thread_loss_per_doubling: 0.0,
        }
    }

    fn rank(owned: u64, work: u64, ghosts: u64, partners: u32) -> RankLoad {
        RankLoad {
            owned,
            work,
            ghosts_in: ghosts,
            ghosts_out: ghosts,
            partners_in: partners,
            partners_out: partners,
            entries: 0,
            ghost_pairs: 0,
        }
    }

    #[test]
    fn the_solver_sends_eighteen_values_per_ghost_in_3d_without_rebuilds() {
        // 3D isothermal impact: pass 1 declares density, temperature, p/rho^2
        // and the 3 x 3 stress (12 values); no conduction.
        let t = Traffic::of_solver(3, [12, 0], 0.0, 0);
        assert_eq!(t.values_per_ghost, 18.0);
        assert_eq!(t.bytes_per_ghost(), 144.0);
        assert_eq!((t.exchanges, t.collectives), (2.0, 1.0));
        // Rebuilding every step: the 9-value record instead of the 6-value
        // update, one more exchange (the migration), two count all-to-alls.
        let r = Traffic::of_solver(3, [12, 3], 1.0, 100);
        assert_eq!(r.values_per_ghost, 9.0 + 15.0);
        assert_eq!(r.exchanges, 4.0);
        assert_eq!(r.collectives, 3.02);
    }

    #[test]
    fn a_step_is_the_slowest_compute_plus_the_slowest_exchange() {
        let traffic = Traffic::of_solver(3, [12, 0], 0.0, 0);
        // Rank 0: 1e6 work, 1000 particles, 2000 ghosts from 1 partner;
        // rank 1: 0.5e6 work, 3000 ghosts from 2 partners.
        let loads = [rank(1000, 1_000_000, 2000, 1), rank(1000, 500_000, 3000, 2)];
        let p = predict(&costs(), &traffic, &loads, 1, 1.0, 0.0);
        // compute: 1e6 * 1e-8 + 1000 * 1e-7 = 0.0101
        assert!((p.compute - 0.0101).abs() < 1e-15, "{p:?}");
        // comm: rank 1: 2 exchanges * 2 partners * 1e-5 + 3000 * 144 * 1e-9
        // = 4e-5 + 4.32e-4; one collective of 1 stage: 2e-5.
        assert!((p.communication - (4e-5 + 4.32e-4 + 2e-5)).abs() < 1e-15, "{p:?}");
        // serial: 1.5e6 * 1e-8 + 2000 * 1e-7 = 0.0152
        assert!((p.serial - 0.0152).abs() < 1e-15);
        assert!((p.efficiency - 0.0152 / (2.0 * p.step)).abs() < 1e-15);
        // Slower bytes: only the byte term grows.
        let slow = predict(&costs().bytes_times(10.0), &traffic, &loads, 1, 1.0, 0.0);
        assert!((slow.communication - (4e-5 + 4.32e-3 + 2e-5)).abs() < 1e-15);
    }

    #[test]
    fn threads_share_the_busy_time_but_not_the_rest() {
        let traffic = Traffic::of_solver(3, [12, 0], 0.0, 0);
        let one = [rank(1000, 1_000_000, 0, 0)];
        let mut c = costs();
        // One rank never communicates; 4 perfect threads: 0.01 / 4 + 1e-4.
        let p = predict(&c, &traffic, &one, 4, 1.0, 0.0);
        assert_eq!(p.communication, 0.0);
        assert!((p.compute - (0.0025 + 1e-4)).abs() < 1e-15);
        assert!((p.efficiency - 0.0101 / (4.0 * 0.0026)).abs() < 1e-12);
        // A tenth not shared and blocks 10 % out of balance:
        // 0.01 * (0.1 + 0.9 * 1.1 / 4) + 1e-4.
        c.busy_serial_fraction = 0.1;
        let p = predict(&c, &traffic, &one, 4, 1.1, 0.0);
        assert!((p.compute - (0.01 * (0.1 + 0.2475) + 1e-4)).abs() < 1e-15);
        // Losing 10 % per doubling: 4 threads are two doublings, 0.9^2.
        let p = predict(&c.threads_losing(0.1), &traffic, &one, 4, 1.1, 0.0);
        assert!((p.compute - (0.01 * (0.1 + 0.2475) / 0.81 + 1e-4)).abs() < 1e-15);
        // The serial time is one thread's: no loss.
        assert!((p.serial - 0.0101).abs() < 1e-15);
    }

    #[test]
    fn attraction_terms_are_priced_once_per_pair_on_a_core_and_twice_across_ranks() {
        let traffic = Traffic::of_solver(3, [12, 0], 0.0, 0);
        let mut c = costs();
        c.seconds_per_work = 0.0;
        c.seconds_per_particle = 0.0;
        c.seconds_per_attraction_term = 1e-8;
        // Two ranks of 1000 entries each, 200 of them to the other's
        // particles (its ghosts): 400 pairs of its own (800 entries) and
        // 200 pairs with ghosts, 600 terms per rank.
        let mut loads = [rank(10, 0, 5, 1), rank(10, 0, 5, 1)];
        for r in &mut loads {
            r.entries = 1000;
            r.ghost_pairs = 200;
        }
        assert_eq!(loads[0].attraction_terms(), 600.0);
        let p = predict(&c, &traffic, &loads, 1, 1.0, 0.0);
        assert!((p.compute - 600e-8).abs() < 1e-18, "{p:?}");
        // One core computes the 1000 pairs of both once.
        assert!((p.serial - 1000e-8).abs() < 1e-18, "{p:?}");
        // Two threads whose blocks share a tenth more terms: 660 terms on
        // each thread's half (perfect threads, f = 0).
        let p = predict(&c, &traffic, &loads, 2, 1.0, 0.1);
        assert!((p.compute - 330e-8).abs() < 1e-18, "{p:?}");
        assert!((p.serial - 1000e-8).abs() < 1e-18, "{p:?}");
    }
}
