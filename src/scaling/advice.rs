//! Ranks x threads for a scene on C cores (`dropmpi check SCENE --cores C`),
//! from the scaling model and the costs `scripts/scaling.sh` measured.
//!
//! A scene is seen in one or more states of its fluid on the split axis and
//! the second axis (`Spread`: for `check`, the unrelaxed start and, with a
//! domain box, the same particles spread evenly across it, an impact's film
//! at its widest). Each state is cut by the solver's own code into plain
//! slabs and into every grid of columns x slabs per column the rank count
//! allows (`SlabGrid`, the halo plan of `decompose::loads`), every split
//! P x T = C with every grid is predicted with `cost::predict` in every
//! state, and the split with the shortest mean step is the advice. Pure:
//! the costs come in as an argument (`measured_costs()` parses the copy the
//! study writes into the source).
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
use super::decompose::{loads, Neighbourhood, RankLoad, SlabGrid};

/// The costs `scripts/scaling.sh` measured (it writes this file; the
/// machine and date are in docs/scaling.md).
pub const MEASURED_COSTS: &str = include_str!("measured_costs.json");

/// `MEASURED_COSTS`, parsed (a unit test checks that it parses).
pub fn measured_costs() -> Costs {
    serde_json::from_str(MEASURED_COSTS).expect("src/scaling/measured_costs.json is the study's own output")
}

/// A state of a scene's fluid as the advice sees it: its particles'
/// coordinates along the split axis and the second axis (at most `POINTS`
/// of them, each standing for an equal share of `particles`), each particle
/// with `work_per_particle` units of work (1 plus its list entries, as
/// `cost::Costs` counts them).
#[derive(Clone, Debug, PartialEq)]
pub struct Spread {
    /// (split axis, second axis) of each point.
    points: Vec<[f64; 2]>,
    particles: u64,
    /// The widths the particles span along the two axes.
    extent: [f64; 2],
    work_per_particle: f64,
    /// Where a particle's neighbours lie: the scene's ball, or its disc in 2D.
    neighbourhood: Neighbourhood,
}

/// The spread is represented by at most this many points: the slabs' faces
/// and ghost counts then come from the solver's code at any particle count,
/// in a time that does not grow with it.
pub const POINTS: usize = 20_000;

/// The fractional parts of k times these spread points evenly over a square
/// with no two sharing a coordinate (the R2 sequence: 1/g and 1/g^2 with
/// g^3 = g + 1). A square lattice of 20000 points would give slabs only 141
/// distinct places to cut.
const R2: [f64; 2] = [0.754_877_666_246_692_7, 0.569_840_290_998_053_3];

impl Spread {
    /// `particles` spread evenly over `0..extent[0]` x `0..extent[1]` (an
    /// impact's film at its widest filling the domain box). A zero or
    /// unknown extent puts them all at one place along that axis.
    pub fn even(particles: u64, extent: [f64; 2], work_per_particle: f64, neighbourhood: Neighbourhood) -> Self {
        let n = (particles as usize).clamp(1, POINTS);
        let extent = extent.map(|e| if e.is_finite() && e > 0.0 { e } else { 0.0 });
        Self {
            points: (0..n)
                .map(|k| {
                    let at = |a: usize| extent[a] * (0.5 + k as f64 * R2[a]).fract();
                    [at(0), at(1)]
                })
                .collect(),
            particles,
            extent,
            work_per_particle,
            neighbourhood,
        }
    }

    /// The particles at these coordinates (about one in k kept when there
    /// are more than `POINTS`: those whose index hashes to 0 modulo k. Every
    /// k-th particle of a lattice in storage order would keep every k-th
    /// row of it along the fastest axis, and slabs across that axis would
    /// see a coarser lattice than the solver does).
    pub fn of_coordinates(coordinates: &[[f64; 2]], work_per_particle: f64, neighbourhood: Neighbourhood) -> Self {
        let every = coordinates.len().div_ceil(POINTS).max(1) as u64;
        let kept = |k: usize| ((k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 32).is_multiple_of(every);
        let mut points: Vec<[f64; 2]> = (0..coordinates.len())
            .filter(|&k| kept(k))
            .map(|k| coordinates[k])
            .collect();
        if points.is_empty() {
            points.push([0.0; 2]);
        }
        let span = |a: usize| {
            let (lo, hi) = coordinates
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                    (lo.min(x[a]), hi.max(x[a]))
                });
            (hi - lo).max(0.0)
        };
        Self {
            points,
            particles: coordinates.len() as u64,
            extent: [span(0), span(1)],
            work_per_particle,
            neighbourhood,
        }
    }

    pub fn particles(&self) -> u64 {
        self.particles
    }

    /// The widths the particles span along the split and the second axis.
    pub fn extents(&self) -> [f64; 2] {
        self.extent
    }

    pub fn work_per_particle(&self) -> f64 {
        self.work_per_particle
    }

    /// The loads per rank of this spread cut as the solver cuts it into
    /// `shape` = [columns, slabs per column] (`SlabGrid`; [P, 1] is plain
    /// slabs) with ghosts within `halo`, in particles. The points sit in a
    /// 3D cloud with the split axis as x and the second as z, the axes
    /// `decompose::NeighbourShares` cuts: the pairs with ghosts are each
    /// ghost's entries times the share of its neighbours in the rank's box
    /// (in the scene's ball, or in 2D its disc, which lies in that x-z plane).
    fn loads(&self, shape: [usize; 2], halo: f64) -> Vec<RankLoad> {
        let work = self.work_per_particle.round().max(1.0) as u64;
        let cloud: Vec<([f64; 3], u64)> = self.points.iter().map(|&[a, b]| ([a, 0.0, b], work)).collect();
        let share = self.particles.max(1) as f64 / cloud.len() as f64;
        let grid = SlabGrid::balanced(&cloud, [0, 2], shape, halo);
        let particles = |n: u64| (n as f64 * share).round() as u64;
        let entries_per_particle = (self.work_per_particle - 1.0).max(0.0);
        loads(&cloud, &grid, halo, self.neighbourhood)
            .ranks
            .iter()
            .map(|r| {
                let owned = particles(r.owned);
                RankLoad {
                    owned,
                    work: (owned as f64 * self.work_per_particle).round() as u64,
                    ghosts_in: particles(r.ghosts_in),
                    ghosts_out: particles(r.ghosts_out),
                    partners_in: r.partners_in,
                    partners_out: r.partners_out,
                    entries: (owned as f64 * entries_per_particle).round() as u64,
                    ghost_pairs: (r.ghost_pairs as f64 * share * entries_per_particle / (work - 1).max(1) as f64)
                        .round() as u64,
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
    /// The ranks' grid: `decomposition.slabs_per_column` (1: plain slabs).
    pub slabs_per_column: usize,
    /// One per state, in the order given.
    pub predictions: Vec<Prediction>,
}

impl Layout {
    /// The mean of the predicted steps over the states: the run's time per
    /// step if it spends as many steps in each.
    pub fn mean_step(&self) -> f64 {
        self.predictions.iter().map(|p| p.step).sum::<f64>() / self.predictions.len().max(1) as f64
    }

    /// Columns of slabs across the split axis.
    pub fn columns(&self) -> usize {
        self.ranks / self.slabs_per_column.max(1)
    }
}

/// The most threads per rank the advice gives: the most the scaling study
/// models (docs/scaling.md, T = 1 to 16), and no more than the cores of a
/// usual cluster node, which a rank's threads cannot leave.
pub const MAX_THREADS_PER_RANK: usize = 16;

/// Every split of `cores` into ranks x threads (ranks x threads = cores) with
/// at most `MAX_THREADS_PER_RANK` threads, and of the ranks into columns x
/// slabs per column (every divisor of the ranks), threads ascending, then
/// slabs per column ascending, each predicted for every state of `states`
/// with ghosts within `halo`.
pub fn layouts(costs: &Costs, traffic: &Traffic, states: &[Spread], halo: f64, cores: usize) -> Vec<Layout> {
    let cores = cores.max(1);
    let mut all = Vec::new();
    for threads in (1..=cores.min(MAX_THREADS_PER_RANK)).filter(|&t| cores.is_multiple_of(t)) {
        let ranks = cores / threads;
        for per_column in (1..=ranks).filter(|&k| ranks.is_multiple_of(k)) {
            all.push(Layout {
                ranks,
                threads,
                slabs_per_column: per_column,
                predictions: states
                    .iter()
                    // Threads' blocks even, and no pairs across them: the
                    // advice does not place a rank's rows in its blocks.
                    .map(|s| {
                        predict(
                            costs,
                            traffic,
                            &s.loads([ranks / per_column, per_column], halo),
                            threads,
                            1.0,
                            0.0,
                        )
                    })
                    .collect(),
            });
        }
    }
    all
}

/// How much faster a layout with more slabs per column must be predicted
/// to win: a symmetric drop cut across x or across z has the same loads up
/// to the last bits of the spread's points, and the model is not that
/// exact, so near-ties go to the simpler cut (plain slabs before a grid).
pub const GRID_MARGIN: f64 = 0.01;

/// The split of `layouts` with the shortest mean step over the states;
/// among equally fast ones, the one with the most ranks; a layout with
/// more slabs per column than the best so far only when it is faster by
/// more than `GRID_MARGIN`.
pub fn best_layout(costs: &Costs, traffic: &Traffic, states: &[Spread], halo: f64, cores: usize) -> Layout {
    layouts(costs, traffic, states, halo, cores)
        .into_iter()
        .reduce(|best, next| {
            let needed = if next.slabs_per_column > best.slabs_per_column {
                1.0 - GRID_MARGIN
            } else {
                1.0
            };
            if next.mean_step() < best.mean_step() * needed {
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
        vec![Spread::even(8_460_000, [345.0; 2], 790.0, Neighbourhood::Ball)]
    }

    #[test]
    fn the_committed_costs_parse_and_are_positive() {
        let c = measured_costs();
        assert!(c.seconds_per_work > 0.0 && c.seconds_per_byte > 0.0 && c.latency > 0.0);
        assert!((0.0..1.0).contains(&c.busy_serial_fraction));
    }

    #[test]
    fn a_spread_keeps_its_count_and_extent_with_fewer_points() {
        let even = Spread::even(8_460_000, [345.0, 20.0], 790.0, Neighbourhood::Ball);
        assert_eq!(even.points.len(), POINTS);
        assert_eq!(even.particles(), 8_460_000);
        assert_eq!(even.extents(), [345.0, 20.0]);
        assert!(even
            .points
            .iter()
            .all(|p| (0.0..345.0).contains(&p[0]) && (0.0..20.0).contains(&p[1])));
        let coordinates: Vec<[f64; 2]> = (0..50_001).map(|k| [k as f64 * 0.01, (k % 100) as f64]).collect();
        let sampled = Spread::of_coordinates(&coordinates, 100.0, Neighbourhood::Ball);
        assert!(sampled.points.len() <= POINTS + POINTS / 10, "{}", sampled.points.len());
        assert_eq!(sampled.particles(), 50_001);
        assert_eq!(sampled.extents(), [500.0, 99.0]);
        // The loads of the points, in particles: every particle owned once,
        // on slabs and on a grid.
        for shape in [[7, 1], [2, 3]] {
            let owned: u64 = sampled.loads(shape, 5.4).iter().map(|r| r.owned).sum();
            assert!(owned.abs_diff(50_001) <= 7, "{shape:?}: {owned}");
        }
        assert_eq!(
            Spread::of_coordinates(&[], 1.0, Neighbourhood::Ball).extents(),
            [0.0, 0.0]
        );
    }

    /// A lattice in storage order (x fastest), thinned to `POINTS`, keeps
    /// points in every one of its columns along x: taking every k-th
    /// point would keep every k-th column, and slabs across x would see a
    /// lattice k times coarser (it made a ball's slabs across x look 3 %
    /// less balanced than across z).
    #[test]
    fn thinning_a_lattice_keeps_all_its_columns() {
        let side = 300;
        let lattice: Vec<[f64; 2]> = (0..side * side)
            .map(|k| [(k % side) as f64, (k / side) as f64])
            .collect();
        let sampled = Spread::of_coordinates(&lattice, 100.0, Neighbourhood::Ball);
        assert!(sampled.points.len() < lattice.len() / 3, "{}", sampled.points.len());
        let mut columns: Vec<u64> = sampled.points.iter().map(|p| p[0] as u64).collect();
        columns.sort_unstable();
        columns.dedup();
        assert_eq!(columns.len(), side);
    }

    /// A 2D scene's neighbours lie in a disc: across the faces of plain
    /// slabs its ghosts pair with (2/(3 pi)) / (3/16) = 1.13 times the
    /// entries a ball's would (the two mean shares across a plane), with
    /// the same ghosts.
    #[test]
    fn a_2d_scene_prices_its_ghost_pairs_with_the_disc() {
        let of = |n| Spread::even(1_000_000, [400.0, 40.0], 300.0, n).loads([16, 1], 5.4);
        let (ball, disc) = (of(Neighbourhood::Ball), of(Neighbourhood::Disc));
        let sum = |l: &[RankLoad], f: fn(&RankLoad) -> u64| l.iter().map(f).sum::<u64>();
        assert_eq!(sum(&ball, |r| r.ghosts_in), sum(&disc, |r| r.ghosts_in));
        let ratio = sum(&disc, |r| r.ghost_pairs) as f64 / sum(&ball, |r| r.ghost_pairs) as f64;
        let expected = 2.0 / (3.0 * std::f64::consts::PI) / (3.0 / 16.0);
        assert!((ratio / expected - 1.0).abs() < 0.01, "{ratio} against {expected}");
    }

    /// The film (10M particles over the impact's spread, in x and
    /// z) on 256 cores is cut into a grid, predicted faster than the best
    /// plain slabs; a film thinner than the halo along the second axis is
    /// never cut across it.
    #[test]
    fn a_wide_film_gets_a_grid_and_a_thin_one_slabs() {
        let costs = measured_costs();
        let all = layouts(&costs, &traffic(), &film(), 5.4, 256);
        let best = best_layout(&costs, &traffic(), &film(), 5.4, 256);
        assert!(best.slabs_per_column > 1 && best.columns() > 1, "{best:?}");
        let slabs = all
            .iter()
            .filter(|l| l.slabs_per_column == 1)
            .map(Layout::mean_step)
            .fold(f64::INFINITY, f64::min);
        assert!(best.mean_step() < slabs, "{best:?} against slabs at {slabs}");
        assert!(all
            .iter()
            .all(|l| l.ranks * l.threads == 256 && l.ranks % l.slabs_per_column == 0));
        let thin = [Spread::even(8_460_000, [345.0, 3.0], 790.0, Neighbourhood::Ball)];
        let l = best_layout(&costs, &traffic(), &thin, 5.4, 64);
        assert_eq!(l.slabs_per_column, 1, "{l:?}");
    }

    #[test]
    fn every_core_is_used_and_none_twice() {
        let costs = measured_costs();
        // Every core count to 40 with few points; counts with many points
        // (a spread thinned to `POINTS`) at a few, for time.
        for cores in 1..=40 {
            let many = [7, 12, 40].contains(&cores);
            for extent in [0.0, 20.0, 345.0, f64::NAN] {
                for particles in [1, 500, 25_000, 8_460_000] {
                    if particles > 500 && !many {
                        continue;
                    }
                    let states = [Spread::even(particles, [extent; 2], 790.0, Neighbourhood::Ball)];
                    let l = best_layout(&costs, &traffic(), &states, 5.4, cores);
                    assert_eq!(
                        l.ranks * l.threads,
                        cores,
                        "{particles} over {extent} on {cores} cores: {l:?}"
                    );
                    assert!(l.threads <= MAX_THREADS_PER_RANK, "{cores} cores: {l:?}");
                    assert!(l.ranks.is_multiple_of(l.slabs_per_column), "{cores} cores: {l:?}");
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
        // The small drop: of plain slabs, the fastest has threads (a slab
        // per core would be a fiftieth of the halo wide); a grid cuts it
        // into boxes a third of the halo wide, still far below the film's
        // efficiency on the same cores.
        let small = [Spread::even(24_656, [28.2; 2], 1169.0, Neighbourhood::Ball)];
        let on_slabs = layouts(&costs, &traffic(), &small, 5.4, 256)
            .into_iter()
            .filter(|l| l.slabs_per_column == 1)
            .reduce(|best, next| {
                if next.mean_step() < best.mean_step() {
                    next
                } else {
                    best
                }
            })
            .expect("plain slabs are among the layouts");
        assert!(on_slabs.ranks < 256 && on_slabs.threads > 1, "{on_slabs:?}");
        let drop = best_layout(&costs, &traffic(), &small, 5.4, 256);
        assert!(drop.mean_step() < on_slabs.mean_step(), "{drop:?} against {on_slabs:?}");
        assert!(
            drop.predictions[0].efficiency < 0.5 && cheap.predictions[0].efficiency > 0.8,
            "{drop:?} against the film's {cheap:?}"
        );
    }

    /// The advice is the split of the shortest mean step over the states
    /// (48 cores of the film and of the ball), and one rank has no messages
    /// (16 cores).
    #[test]
    fn the_advice_is_the_fastest_of_all_splits() {
        let costs = measured_costs();
        let states = [
            Spread::even(8_460_000, [345.0; 2], 790.0, Neighbourhood::Ball),
            Spread::even(8_460_000, [34.5; 2], 790.0, Neighbourhood::Ball),
        ];
        let all = layouts(&costs, &traffic(), &states, 5.4, 48);
        let mut splits: Vec<_> = all.iter().map(|l| (l.ranks, l.threads)).collect();
        splits.dedup();
        assert_eq!(
            splits,
            [(48, 1), (24, 2), (16, 3), (12, 4), (8, 6), (6, 8), (4, 12), (3, 16)]
        );
        // Each split with every grid of its ranks, plain slabs first.
        for (ranks, threads) in splits {
            let grids: Vec<usize> = all
                .iter()
                .filter(|l| (l.ranks, l.threads) == (ranks, threads))
                .map(|l| l.slabs_per_column)
                .collect();
            let divisors: Vec<usize> = (1..=ranks).filter(|k| ranks % k == 0).collect();
            assert_eq!(grids, divisors, "{ranks} x {threads}");
        }
        // The fastest, or a simpler cut within `GRID_MARGIN` of it.
        let best = best_layout(&costs, &traffic(), &states, 5.4, 48);
        assert!(
            all.iter()
                .all(|l| l.mean_step() >= best.mean_step() * (1.0 - GRID_MARGIN)),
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
