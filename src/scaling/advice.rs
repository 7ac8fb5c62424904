//! Ranks x threads for a scene on C cores (`dropmpi check SCENE --cores C`),
//! from the scaling model and the costs `scripts/scaling.sh` measured.
//!
//! A scene is seen in one or more states of its fluid along the split axis
//! (`Spread`: for `check`, the unrelaxed start and, with a domain box, the
//! same particles spread evenly across it, an impact's film at its widest).
//! Each state is split into slabs by the solver's own code
//! (`decompose::balanced_slabs`, the halo plan of `decompose::loads`), every
//! split P x T = C is predicted with `cost::predict` in every state, and the
//! split with the shortest mean step is the advice. Pure: the costs come in
//! as an argument (`measured_costs()` parses the copy the study writes into
//! the source).
//!
//! Why not a rule of thumb: the one this replaced (slabs at least four halo
//! widths wide, the cores left over as threads) asked for 16 ranks x 16
//! threads for a 10M-particle film on 256 cores, which the model, with the
//! costs of threads started per pass, put far below 256 ranks x 1 thread.
//! Which wins depends on the particle count, the spread and the costs (the
//! part of a step threads do not share was a fifth of it then, and is a
//! hundredth or so with the kept crew), so the advice asks the model.
//!
//! Threads per rank stop at `MAX_THREADS_PER_RANK`: the threads of a rank
//! share one node's memory, and the model knows neither the node's cores
//! nor the memory bandwidth its threads share (f is measured on 2 threads
//! and extended by Amdahl's law).

use super::cost::{predict, Costs, Prediction, Traffic};
use super::decompose::{balanced_slabs, loads, RankLoad};

/// The costs `scripts/scaling.sh` measured (it writes this file; the
/// machine and date are in docs/scaling.md).
pub const MEASURED_COSTS: &str = include_str!("measured_costs.json");

/// `MEASURED_COSTS`, parsed (a unit test checks that it parses).
pub fn measured_costs() -> Costs {
    serde_json::from_str(MEASURED_COSTS).expect("src/scaling/measured_costs.json is the study's own output")
}

/// A state of a scene's fluid as the advice sees it: its particles'
/// coordinates along the split axis (at most `POINTS` of them, each standing
/// for an equal share of `particles`), each particle with
/// `work_per_particle` units of work (1 plus its list entries, as
/// `cost::Costs` counts them).
#[derive(Clone, Debug, PartialEq)]
pub struct Spread {
    points: Vec<f64>,
    particles: u64,
    /// The width the particles span.
    extent: f64,
    work_per_particle: f64,
}

/// The spread is represented by at most this many points along the axis:
/// the slabs' faces and ghost counts then come from the solver's code at
/// any particle count, in a time that does not grow with it.
pub const POINTS: usize = 20_000;

impl Spread {
    /// `particles` spread evenly over `0..extent` (an impact's film at its
    /// widest filling the domain box). A zero or unknown extent puts them
    /// all at one place.
    pub fn even(particles: u64, extent: f64, work_per_particle: f64) -> Self {
        let n = (particles as usize).clamp(1, POINTS);
        let extent = if extent.is_finite() && extent > 0.0 {
            extent
        } else {
            0.0
        };
        Self {
            points: (0..n).map(|k| extent * (k as f64 + 0.5) / n as f64).collect(),
            particles,
            extent,
            work_per_particle,
        }
    }

    /// The particles at these coordinates (every k-th kept when there are
    /// more than `POINTS`).
    pub fn of_coordinates(coordinates: &[f64], work_per_particle: f64) -> Self {
        let every = coordinates.len().div_ceil(POINTS).max(1);
        let mut points: Vec<f64> = coordinates.iter().step_by(every).copied().collect();
        if points.is_empty() {
            points.push(0.0);
        }
        let (lo, hi) = coordinates
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            });
        Self {
            points,
            particles: coordinates.len() as u64,
            extent: (hi - lo).max(0.0),
            work_per_particle,
        }
    }

    pub fn particles(&self) -> u64 {
        self.particles
    }

    /// The width the particles span (the box's, for `even`).
    pub fn extent(&self) -> f64 {
        self.extent
    }

    pub fn work_per_particle(&self) -> f64 {
        self.work_per_particle
    }

    /// The loads per rank of `ranks` slabs of this spread with ghosts
    /// within `halo`, in particles.
    fn loads(&self, ranks: usize, halo: f64) -> Vec<RankLoad> {
        let cloud: Vec<([f64; 3], u64)> = self.points.iter().map(|&x| ([x, 0.0, 0.0], 1)).collect();
        let share = self.particles.max(1) as f64 / cloud.len() as f64;
        let slabs = balanced_slabs(&cloud, 0, ranks, halo);
        let particles = |n: u64| (n as f64 * share).round() as u64;
        loads(&cloud, &slabs, halo)
            .ranks
            .iter()
            .map(|r| {
                let owned = particles(r.owned);
                let entries_per_particle = (self.work_per_particle - 1.0).max(0.0);
                let ghosts_in = particles(r.ghosts_in);
                RankLoad {
                    owned,
                    work: (owned as f64 * self.work_per_particle).round() as u64,
                    ghosts_in,
                    ghosts_out: particles(r.ghosts_out),
                    partners_in: r.partners_in,
                    partners_out: r.partners_out,
                    entries: (owned as f64 * entries_per_particle).round() as u64,
                    // A ghost layer a halo wide, uniform: on average 3/16 of
                    // a ghost's neighbours are on this side (`decompose::BallShares`).
                    ghost_pairs: (ghosts_in as f64 * entries_per_particle * 3.0 / 16.0).round() as u64,
                }
            })
            .collect()
    }
}

/// One split of the cores and its predicted step in each state.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub ranks: usize,
    pub threads: usize,
    /// One per state, in the order given.
    pub predictions: Vec<Prediction>,
}

impl Layout {
    /// The mean of the predicted steps over the states: the run's time per
    /// step if it spends as many steps in each.
    pub fn mean_step(&self) -> f64 {
        self.predictions.iter().map(|p| p.step).sum::<f64>() / self.predictions.len().max(1) as f64
    }
}

/// The most threads per rank the advice gives: the most the scaling study
/// models (docs/scaling.md, T = 1 to 16), and no more than the cores of a
/// usual cluster node, which a rank's threads cannot leave.
pub const MAX_THREADS_PER_RANK: usize = 16;

/// Every split of `cores` into ranks x threads (ranks x threads = cores) with
/// at most `MAX_THREADS_PER_RANK` threads, threads ascending, each predicted
/// for every state of `states` with ghosts within `halo`.
pub fn layouts(costs: &Costs, traffic: &Traffic, states: &[Spread], halo: f64, cores: usize) -> Vec<Layout> {
    let cores = cores.max(1);
    (1..=cores.min(MAX_THREADS_PER_RANK))
        .filter(|&t| cores.is_multiple_of(t))
        .map(|threads| {
            let ranks = cores / threads;
            Layout {
                ranks,
                threads,
                predictions: states
                    .iter()
                    // Threads' blocks even, and no pairs across them: the
                    // advice knows the fluid along one axis only.
                    .map(|s| predict(costs, traffic, &s.loads(ranks, halo), threads, 1.0, 0.0))
                    .collect(),
            }
        })
        .collect()
}

/// The split of `layouts` with the shortest mean step over the states;
/// among equally fast ones, the one with the most ranks.
pub fn best_layout(costs: &Costs, traffic: &Traffic, states: &[Spread], halo: f64, cores: usize) -> Layout {
    layouts(costs, traffic, states, halo, cores)
        .into_iter()
        .reduce(|best, next| {
            if next.mean_step() < best.mean_step() {
                next
            } else {
                best
            }
        })
        .expect("1 divides every core count")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traffic() -> Traffic {
        Traffic::of_solver(3, [13, 0], 0.2, 100)
    }

    /// A 3D film of about 10M particles over the impact's 345-wide spread.
    fn film() -> Vec<Spread> {
        vec![Spread::even(8_460_000, 345.0, 790.0)]
    }

    #[test]
    fn the_committed_costs_parse_and_are_positive() {
        let c = measured_costs();
        assert!(c.seconds_per_work > 0.0 && c.seconds_per_byte > 0.0 && c.latency > 0.0);
        assert!((0.0..1.0).contains(&c.busy_serial_fraction));
    }

    #[test]
    fn a_spread_keeps_its_count_and_extent_with_fewer_points() {
        let even = Spread::even(8_460_000, 345.0, 790.0);
        assert_eq!(even.points.len(), POINTS);
        assert_eq!(even.particles(), 8_460_000);
        assert_eq!(even.extent(), 345.0);
        let coordinates: Vec<f64> = (0..50_001).map(|k| k as f64 * 0.01).collect();
        let sampled = Spread::of_coordinates(&coordinates, 100.0);
        assert!(sampled.points.len() <= POINTS);
        assert_eq!(sampled.particles(), 50_001);
        assert_eq!(sampled.extent(), 500.0);
        // The loads of the points, in particles: every particle owned once.
        let owned: u64 = sampled.loads(7, 5.4).iter().map(|r| r.owned).sum();
        assert!(owned.abs_diff(50_001) <= 7, "{owned}");
        assert_eq!(Spread::of_coordinates(&[], 1.0).extent(), 0.0);
    }

    #[test]
    fn every_core_is_used_and_none_twice() {
        let costs = measured_costs();
        for cores in 1..=40 {
            for extent in [0.0, 20.0, 345.0, f64::NAN] {
                for particles in [1, 500, 25_000, 8_460_000] {
                    let states = [Spread::even(particles, extent, 790.0)];
                    let l = best_layout(&costs, &traffic(), &states, 5.4, cores);
                    assert_eq!(
                        l.ranks * l.threads,
                        cores,
                        "{particles} over {extent} on {cores} cores: {l:?}"
                    );
                    assert!(l.threads <= MAX_THREADS_PER_RANK, "{cores} cores: {l:?}");
                }
            }
        }
    }

    /// With threads that share nothing of a step (f = 1) and communication
    /// free, more ranks are always faster: all ranks.
    #[test]
    fn useless_threads_and_free_messages_give_one_rank_per_core() {
        let costs = Costs {
            busy_serial_fraction: 1.0,
            latency: 0.0,
            seconds_per_byte: 0.0,
            reduction_latency: 0.0,
            ..measured_costs()
        };
        let l = best_layout(&costs, &traffic(), &film(), 5.4, 64);
        assert_eq!((l.ranks, l.threads), (64, 1));
    }

    /// With perfect threads (f = 0, no unthreaded rest) and any cost per
    /// message, the fewest ranks win: one rank of C threads up to
    /// `MAX_THREADS_PER_RANK` cores, ranks of that many threads beyond.
    #[test]
    fn perfect_threads_give_the_fewest_ranks() {
        let costs = Costs {
            busy_serial_fraction: 0.0,
            seconds_per_particle: 0.0,
            ..measured_costs()
        };
        let l = best_layout(&costs, &traffic(), &film(), 5.4, 16);
        assert_eq!((l.ranks, l.threads), (1, 16));
        let l = best_layout(&costs, &traffic(), &film(), 5.4, 64);
        assert_eq!((l.ranks, l.threads), (4, MAX_THREADS_PER_RANK));
    }

    /// A dearer byte never asks for more ranks, and bytes dear enough ask
    /// for one rank where one rank may take all the cores (a slab's ghosts
    /// per rank do not shrink with more slabs, so only one rank avoids
    /// them). A small drop (the 3D impact's 25k particles, 28 wide) does
    /// not get a rank per core: its slabs
    /// would be a fiftieth of the halo wide, each holding most of the drop as
    /// ghosts.
    #[test]
    fn dearer_bytes_and_small_drops_ask_for_fewer_ranks() {
        let costs = measured_costs();
        let cheap = best_layout(&costs, &traffic(), &film(), 5.4, 256);
        let dear = best_layout(&costs.bytes_times(100.0), &traffic(), &film(), 5.4, 256);
        assert!(dear.ranks <= cheap.ranks, "{cheap:?} then {dear:?}");
        let dearest = best_layout(&costs.bytes_times(1e4), &traffic(), &film(), 5.4, 256);
        assert!(dearest.ranks <= dear.ranks, "{dear:?} then {dearest:?}");
        let dearest_on_one_node = best_layout(&costs.bytes_times(1e4), &traffic(), &film(), 5.4, 16);
        assert_eq!(
            (dearest_on_one_node.ranks, dearest_on_one_node.threads),
            (1, 16),
            "{dearest_on_one_node:?}"
        );
        let small = [Spread::even(24_656, 28.2, 1169.0)];
        let drop = best_layout(&costs, &traffic(), &small, 5.4, 256);
        assert!(drop.ranks < 256 && drop.threads > 1, "{drop:?}");
    }

    /// The advice is the split of the shortest mean step over the states
    /// (48 cores of the film and of the ball), and one rank has no messages
    /// (16 cores).
    #[test]
    fn the_advice_is_the_fastest_of_all_splits() {
        let costs = measured_costs();
        let states = [
            Spread::even(8_460_000, 345.0, 790.0),
            Spread::even(8_460_000, 34.5, 790.0),
        ];
        let all = layouts(&costs, &traffic(), &states, 5.4, 48);
        let splits: Vec<_> = all.iter().map(|l| (l.ranks, l.threads)).collect();
        assert_eq!(
            splits,
            [(48, 1), (24, 2), (16, 3), (12, 4), (8, 6), (6, 8), (4, 12), (3, 16)]
        );
        let best = best_layout(&costs, &traffic(), &states, 5.4, 48);
        assert!(
            all.iter().all(|l| l.mean_step() >= best.mean_step()),
            "{best:?} of {all:?}"
        );
        assert!(all.iter().all(|l| l.predictions.len() == 2));
        assert!(all[0].predictions[0].communication > 0.0);
        let one_rank = layouts(&costs, &traffic(), &states, 5.4, 16)
            .pop()
            .expect("16 x 1 to 1 x 16");
        assert_eq!((one_rank.ranks, one_rank.threads), (1, 16));
        assert_eq!(one_rank.predictions[0].communication, 0.0);
        // The packed ball's slabs are thinner: more ghosts, a longer step.
        assert!(all[0].predictions[1].step > all[0].predictions[0].step);
    }
}
