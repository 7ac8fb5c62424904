//! Loads per rank of a decomposition: the particles each rank owns, their
//! work, and the ghosts each rank sends and receives, from the solver's own
//! slab code. Slabs are the solver's (`WorkHistogram::balanced_slabs` and
//! `halo_plan`, as `Simulation::rebalance` and `Decomposition::build_halo`
//! use them), and so is the grid of columns on two axes (`domain::grid`):
//! slabs across one axis, and inside each column, slabs across a second
//! axis balanced by that column's own work.

use crate::domain::exchange::for_each_send;
pub use crate::domain::grid::SlabGrid;
use crate::domain::slabs::{Slabs, WorkHistogram};
use crate::threads::RowBlocks;
use std::collections::HashMap;

/// Particles with their work, visited in a fixed order as often as needed
/// (the scaled drops are made again on every visit, never stored).
pub trait Cloud {
    fn visit(&self, f: &mut dyn FnMut([f64; 3], u64));
}

impl Cloud for Vec<([f64; 3], u64)> {
    fn visit(&self, f: &mut dyn FnMut([f64; 3], u64)) {
        for &(p, w) in self {
            f(p, w);
        }
    }
}

/// A way of giving every position an owner rank, with its halo plan.
pub trait Partition {
    fn ranks(&self) -> usize;
    fn owner(&self, p: [f64; 3]) -> usize;
    /// The ranks whose box, widened by `width`, holds `p` (its owner among
    /// them), as the solver's halo plan asks (`Slabs::ranks_within`,
    /// `SlabGrid::ranks_within`).
    fn ranks_within(&self, p: [f64; 3], width: f64) -> Box<dyn Iterator<Item = usize> + '_>;
    /// The box `rank` owns: [lo, hi) per axis (infinite where not cut).
    fn region(&self, rank: usize) -> [[f64; 2]; 3];
}

/// Where a particle's neighbours lie in the model's cloud, whose cut axes
/// are x and z: in a ball (a 3D scene), or in the disc of the x-z plane (a
/// 2D scene, whose split axis and second axis the advice places on x and z).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Neighbourhood {
    Ball,
    Disc,
}

impl Neighbourhood {
    /// The neighbourhood of a scene of `dimensions` (2 or 3).
    pub fn of_dimensions(dimensions: usize) -> Self {
        if dimensions == 2 {
            Self::Disc
        } else {
            Self::Ball
        }
    }
}

/// The share of a particle's neighbours within a radius that lie in a box
/// cut along x and z (y is never cut: the impact's film is thin in y), for
/// neighbours spread uniformly in the ball (or the disc): the ball's volume
/// (the disc's area) in the box over its whole, from a table of the part
/// beyond x > u, z > v (in radii) and inclusion-exclusion. Across one plane
/// at a distance uniform in 0..1 radius, the mean share is 3/16 for the ball
/// and 2/(3 pi) for the disc (a unit test checks both). In a 3D film thinner
/// than the ball the neighbours lie nearer a disc; the work check of
/// docs/scaling.md compares the sums with exact counts.
pub struct NeighbourShares {
    /// beyond[i * (N + 1) + k]: the share with x > u_i and z > v_k,
    /// u_i = -1 + 2 i / N.
    beyond: Vec<f64>,
}

const SHARE_TABLE: usize = 256;

impl NeighbourShares {
    pub fn new(neighbourhood: Neighbourhood) -> Self {
        let n = SHARE_TABLE;
        let h = 2.0 / n as f64;
        // The weight of the cell (x, z) of the grid, at its centre: the
        // ball's chord along y, or 1 inside the disc.
        let chord = |i: usize, k: usize| {
            let (x, z) = (-1.0 + (i as f64 + 0.5) * h, -1.0 + (k as f64 + 0.5) * h);
            let inside = 1.0 - x * x - z * z;
            match neighbourhood {
                Neighbourhood::Ball => 2.0 * inside.max(0.0).sqrt(),
                Neighbourhood::Disc => f64::from(u8::from(inside > 0.0)),
            }
        };
        let side = n + 1;
        let mut beyond = vec![0.0; side * side];
        for i in (0..n).rev() {
            for k in (0..n).rev() {
                beyond[i * side + k] = chord(i, k) + beyond[(i + 1) * side + k] + beyond[i * side + k + 1]
                    - beyond[(i + 1) * side + k + 1];
            }
        }
        let total = beyond[0];
        for b in &mut beyond {
            *b /= total;
        }
        Self { beyond }
    }

    /// The share with x > u and z > v (radii from the particle), bilinear in the table.
    fn beyond(&self, u: f64, v: f64) -> f64 {
        let n = SHARE_TABLE;
        let at = |t: f64| {
            let f = ((t.clamp(-1.0, 1.0) + 1.0) / 2.0 * n as f64).min(n as f64 - 1e-9);
            // f >= 0, so the cast is its floor (without a call to libm's).
            let i = f as usize;
            (i, f - i as f64)
        };
        let ((i, a), (k, b)) = (at(u), at(v));
        let side = n + 1;
        let t = |i: usize, k: usize| self.beyond[i * side + k];
        (1.0 - a) * ((1.0 - b) * t(i, k) + b * t(i, k + 1)) + a * ((1.0 - b) * t(i + 1, k) + b * t(i + 1, k + 1))
    }

    /// The share of the neighbours within `radius` of `p` in `region`.
    pub fn in_region(&self, p: [f64; 3], radius: f64, region: &[[f64; 2]; 3]) -> f64 {
        let [x, _, z] = region;
        let (u0, u1) = ((x[0] - p[0]) / radius, (x[1] - p[0]) / radius);
        let (v0, v1) = ((z[0] - p[2]) / radius, (z[1] - p[2]) / radius);
        (self.beyond(u0, v0) - self.beyond(u1, v0) - self.beyond(u0, v1) + self.beyond(u1, v1)).max(0.0)
    }
}

/// The box of slab r of `slabs`.
fn slab_region(slabs: &Slabs, r: usize) -> [[f64; 2]; 3] {
    let mut region = [[f64::NEG_INFINITY, f64::INFINITY]; 3];
    region[slabs.axis] = [slabs.faces[r], slabs.faces[r + 1]];
    region
}

impl Partition for Slabs {
    fn ranks(&self) -> usize {
        Slabs::ranks(self)
    }

    fn owner(&self, p: [f64; 3]) -> usize {
        Slabs::owner(self, p[self.axis])
    }

    fn ranks_within(&self, p: [f64; 3], width: f64) -> Box<dyn Iterator<Item = usize> + '_> {
        Box::new(Slabs::ranks_within(self, p[self.axis], width))
    }

    fn region(&self, rank: usize) -> [[f64; 2]; 3] {
        slab_region(self, rank)
    }
}

/// The lowest and highest coordinate along `axis`.
fn extent(cloud: &dyn Cloud, axis: usize) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    cloud.visit(&mut |p, _| {
        lo = lo.min(p[axis]);
        hi = hi.max(p[axis]);
    });
    if lo > hi {
        (0.0, 1.0)
    } else {
        (lo, hi)
    }
}

/// The work histogram the solver would make of these particles (bins of
/// `WorkHistogram::for_faces` over their extent), and its balanced slabs.
pub fn balanced_slabs(cloud: &dyn Cloud, axis: usize, ranks: usize, halo_width: f64) -> Slabs {
    let (lo, hi) = extent(cloud, axis);
    let mut histogram = WorkHistogram::for_faces(lo, hi, halo_width);
    cloud.visit(&mut |p, w| histogram.add(p[axis], w));
    histogram.balanced_slabs(axis, ranks)
}

impl SlabGrid {
    /// The solver's grid (`domain::grid`) of these particles: columns across
    /// `axes[0]`, each cut into slabs across `axes[1]` balanced by its own
    /// work, with the bins of `WorkHistogram::for_faces` over their extent.
    pub fn balanced(cloud: &dyn Cloud, axes: [usize; 2], shape: [usize; 2], halo_width: f64) -> Self {
        let across = balanced_slabs(cloud, axes[0], shape[0], halo_width);
        let (lo, hi) = extent(cloud, axes[1]);
        let mut histograms = vec![WorkHistogram::for_faces(lo, hi, halo_width); shape[0]];
        cloud.visit(&mut |p, w| histograms[across.owner(p[axes[0]])].add(p[axes[1]], w));
        SlabGrid::balanced_within(across, &histograms, axes[1], shape[1])
    }
}

impl Partition for SlabGrid {
    fn ranks(&self) -> usize {
        SlabGrid::ranks(self)
    }

    fn owner(&self, p: [f64; 3]) -> usize {
        SlabGrid::owner(self, &p)
    }

    fn ranks_within(&self, p: [f64; 3], width: f64) -> Box<dyn Iterator<Item = usize> + '_> {
        // The grid's iterator borrows the point: collect its few ranks.
        Box::new(SlabGrid::ranks_within(self, &p, width).collect::<Vec<_>>().into_iter())
    }

    fn region(&self, rank: usize) -> [[f64; 2]; 3] {
        let (across, within) = self.extent(rank);
        let mut region = [[f64::NEG_INFINITY, f64::INFINITY]; 3];
        region[self.across.axis] = across;
        region[self.second_axis()] = within;
        region
    }
}

/// One rank's share of a decomposition.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RankLoad {
    pub owned: u64,
    pub work: u64,
    /// Ghosts this rank holds: copies it receives in every halo exchange.
    pub ghosts_in: u64,
    /// Copies of its particles it sends in every halo exchange.
    pub ghosts_out: u64,
    /// Ranks it receives ghosts from.
    pub partners_in: u32,
    /// Ranks it sends ghosts to.
    pub partners_out: u32,
    /// The fluid list entries of its particles (work minus the 1 of each
    /// particle; the few wall entries of the lowest layers included).
    pub entries: u64,
    /// Pairs of its particles with its ghosts: each ghost's entries times
    /// the share of its neighbours in this rank's box (`NeighbourShares`).
    pub ghost_pairs: u64,
}

impl RankLoad {
    /// The attraction's pair terms on one thread (`PairOncePlan::pair_terms`):
    /// a pair of its own particles once, a pair with a ghost once:
    /// (entries - ghost pairs) / 2 + ghost pairs.
    pub fn attraction_terms(&self) -> f64 {
        (self.entries as f64 + self.ghost_pairs as f64) / 2.0
    }
}

/// The loads of every rank, and the work of the busiest rank's particles
/// (in visit order) for its thread blocks.
#[derive(Clone, Debug, PartialEq)]
pub struct Loads {
    pub ranks: Vec<RankLoad>,
    pub busiest: usize,
    pub busiest_rows: Vec<u64>,
    /// The positions of those rows.
    pub busiest_points: Vec<[f64; 3]>,
}

/// Halo plans are made for this many buffered particles at a time: the
/// plan of a rank is the union of the plans of its particles, so it can be
/// made in pieces without holding 100M positions.
const CHUNK: usize = 1 << 21;

/// The loads of `partition` over `cloud` with ghosts within `width`, the
/// neighbours of each particle in `neighbourhood`. The ghosts are counted
/// per pair of ranks that trade any (a map, not ranks x ranks counts,
/// which were 128 MB at 4096 ranks, and no list per receiver per sender).
pub fn loads(cloud: &dyn Cloud, partition: &dyn Partition, width: f64, neighbourhood: Neighbourhood) -> Loads {
    let n = partition.ranks();
    let mut ranks = vec![RankLoad::default(); n];
    cloud.visit(&mut |p, w| {
        let r = &mut ranks[partition.owner(p)];
        r.owned += 1;
        r.work += w;
        r.entries += w.saturating_sub(1);
    });
    let busiest = (0..n)
        .max_by_key(|&r| (ranks[r].work, std::cmp::Reverse(r)))
        .unwrap_or(0);
    // pairs[(from, to)]: ghosts `from` sends `to` per exchange.
    let mut pairs: HashMap<(usize, usize), u64> = HashMap::new();
    let mut ghost_pairs = vec![0.0f64; n];
    let shares = NeighbourShares::new(neighbourhood);
    let regions: Vec<[[f64; 2]; 3]> = (0..n).map(|r| partition.region(r)).collect();
    let mut buckets: Vec<(Vec<[f64; 3]>, Vec<u64>)> = vec![(Vec::new(), Vec::new()); n];
    let mut buffered = 0;
    // One sender's ghosts per receiver, and the receivers it touched.
    let (mut sent, mut touched) = (vec![0u64; n], Vec::new());
    let mut flush = |buckets: &mut Vec<(Vec<[f64; 3]>, Vec<u64>)>| {
        for (from, (points, work)) in buckets.iter_mut().enumerate() {
            if points.is_empty() {
                continue;
            }
            // Each rank's ghost pairs are summed in point order, as from
            // the plan's lists.
            let ranks_within = |p: &[f64; 3]| partition.ranks_within(*p, width);
            for_each_send(from, points, ranks_within, |to, k| {
                if sent[to] == 0 {
                    touched.push(to);
                }
                sent[to] += 1;
                let (p, w) = (points[k as usize], work[k as usize]);
                ghost_pairs[to] += w.saturating_sub(1) as f64 * shares.in_region(p, width, &regions[to]);
            });
            for to in touched.drain(..) {
                *pairs.entry((from, to)).or_insert(0) += std::mem::take(&mut sent[to]);
            }
            points.clear();
            work.clear();
        }
    };
    let (mut busiest_rows, mut busiest_points) = (Vec::new(), Vec::new());
    cloud.visit(&mut |p, w| {
        let r = partition.owner(p);
        if r == busiest {
            busiest_rows.push(w);
            busiest_points.push(p);
        }
        buckets[r].0.push(p);
        buckets[r].1.push(w);
        buffered += 1;
        if buffered == CHUNK {
            flush(&mut buckets);
            buffered = 0;
        }
    });
    flush(&mut buckets);
    for (r, g) in ranks.iter_mut().zip(&ghost_pairs) {
        r.ghost_pairs = g.round() as u64;
    }
    // Integer sums: the map's order changes nothing.
    for (&(from, to), &g) in &pairs {
        ranks[from].ghosts_out += g;
        ranks[from].partners_out += 1;
        ranks[to].ghosts_in += g;
        ranks[to].partners_in += 1;
    }
    Loads {
        ranks,
        busiest,
        busiest_rows,
        busiest_points,
    }
}

/// The attraction's extra pair terms when `threads` blocks share a rank's
/// `rows` at `points` in its box `region`, over its `terms` on one thread
/// (`RankLoad::attraction_terms`): a pair across two blocks is computed by
/// both (`PairOncePlan`). The blocks are taken as slabs across z balanced
/// by work, the cut the solver makes: its rows are cut in storage order,
/// which follows the lattice the drop was made on (z slowest, as the
/// canonical order). Each row's pairs with the blocks above its own are its
/// entries times the share of its neighbours in the rank's box above its
/// block's upper face (`NeighbourShares`, the ball: the model's scenes are
/// 3D). docs/scaling.md compares the share
/// with exact counts and with the terms the solver counted on 1 x 2.
pub fn block_cross_share(
    points: &[[f64; 3]],
    rows: &[u64],
    region: &[[f64; 2]; 3],
    threads: usize,
    width: f64,
    terms: f64,
) -> f64 {
    if threads <= 1 || points.is_empty() || terms <= 0.0 {
        return 0.0;
    }
    let cloud: Vec<([f64; 3], u64)> = points.iter().copied().zip(rows.iter().copied()).collect();
    let blocks = balanced_slabs(&cloud, 2, threads, width);
    let shares = NeighbourShares::new(Neighbourhood::Ball);
    let mut cross = 0.0;
    for (p, w) in &cloud {
        let k = blocks.owner(p[2]);
        if k + 1 < threads && *w > 1 {
            let mut above = *region;
            above[2][0] = above[2][0].max(blocks.faces[k + 1]);
            cross += (w - 1) as f64 * shares.in_region(*p, width, &above);
        }
    }
    cross / terms
}

/// The busiest thread's work over the mean when `RowBlocks::balanced`
/// splits these rows among `threads` (1: even).
pub fn thread_imbalance(rows: &[u64], threads: usize) -> f64 {
    let blocks = RowBlocks::balanced(threads, rows.len(), |i| rows[i]);
    let total: u64 = rows.iter().sum();
    if total == 0 {
        return 1.0;
    }
    let most = blocks
        .blocks()
        .iter()
        .map(|b| rows[b.clone()].iter().sum::<u64>())
        .max()
        .unwrap_or(0);
    most as f64 * threads as f64 / total as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::exchange::{halo_plan, plan_by};

    /// Unit work at x = 0.5, 1.5, ..., 9.5 (one particle each), y = z = 0.
    fn row_of_ten() -> Vec<([f64; 3], u64)> {
        (0..10).map(|k| ([k as f64 + 0.5, 0.0, 0.0], 1)).collect()
    }

    #[test]
    fn slab_loads_count_the_ghosts_halo_plan_sends() {
        // Two slabs of five particles each, face at x = 5 (bins of 0.5 / 32
        // put it at the first bin edge after x = 4.5). Width 2.2: rank 0
        // sends x = 3.5, 4.5 (within 2.2 below the face), rank 1 sends
        // x = 5.5, 6.5.
        let cloud = row_of_ten();
        let slabs = balanced_slabs(&cloud, 0, 2, 16.0);
        assert_eq!(slabs.faces.len(), 3);
        let face = slabs.faces[1];
        assert!(face > 4.5 && face <= 5.5, "{face}");
        let l = loads(&cloud, &slabs, 2.2, Neighbourhood::Ball);
        assert_eq!(l.ranks[0].owned, 5);
        assert_eq!(l.ranks[1].work, 5);
        let expected = RankLoad {
            owned: 5,
            work: 5,
            ghosts_in: 2,
            ghosts_out: 2,
            partners_in: 1,
            partners_out: 1,
            // Unit work is the particle's own 1: no list entries, so no
            // pairs with ghosts either.
            entries: 0,
            ghost_pairs: 0,
        };
        assert_eq!(l.ranks, vec![expected.clone(), expected]);
        // The work breaks the tie for the busiest rank: the lowest.
        assert_eq!(l.busiest, 0);
        assert_eq!(l.busiest_rows, vec![1; 5]);
    }

    /// Across one plane at a distance d uniform in 0..1 radius, the share
    /// of a ball beyond it averages 3/16, and of a disc 2/(3 pi): the
    /// integrals of the cap's volume, pi (1 - d)^2 (2 + d) / 3 over 4 pi / 3,
    /// and of the segment's area, (acos d - d sqrt(1 - d^2)) / pi.
    #[test]
    fn the_shares_across_a_plane_average_the_ball_and_the_disc_integrals() {
        let samples = 2000;
        for (shape, mean) in [
            (Neighbourhood::Ball, 3.0 / 16.0),
            (Neighbourhood::Disc, 2.0 / (3.0 * std::f64::consts::PI)),
        ] {
            let shares = NeighbourShares::new(shape);
            let beyond = |d: f64| {
                let mut region = [[f64::NEG_INFINITY, f64::INFINITY]; 3];
                region[0][0] = d;
                shares.in_region([0.0; 3], 1.0, &region)
            };
            let got = (0..samples)
                .map(|k| beyond((k as f64 + 0.5) / samples as f64))
                .sum::<f64>()
                / samples as f64;
            assert!((got / mean - 1.0).abs() < 0.005, "{shape:?}: {got} against {mean}");
            // Across z the same (the table is symmetric), and the whole plane's far side is half.
            let mut far_z = [[f64::NEG_INFINITY, f64::INFINITY]; 3];
            far_z[2][0] = 0.3;
            assert!((shares.in_region([0.0; 3], 1.0, &far_z) - beyond(0.3)).abs() < 1e-9);
            assert!((beyond(0.0) - 0.5).abs() < 1e-3, "{shape:?}: {}", beyond(0.0));
        }
    }

    #[test]
    fn thin_slabs_send_ghosts_to_every_rank_within_the_halo() {
        // Five slabs of two particles (2 wide) and a halo of 3: a middle
        // rank's particles go to two ranks each side (3 > 2), the
        // outermost particles to one fewer.
        let cloud = row_of_ten();
        let slabs = balanced_slabs(&cloud, 0, 5, 16.0);
        let l = loads(&cloud, &slabs, 3.0, Neighbourhood::Ball);
        let ghosts: Vec<u64> = l.ranks.iter().map(|r| r.ghosts_in).collect();
        // Rank 0 [0, 2): ghosts from x in [2, 5): 2.5, 3.5, 4.5 -> 3.
        // Rank 2 [4, 6): x in [1, 4) and [6, 9): 6.
        assert_eq!(ghosts, vec![3, 5, 6, 5, 3]);
        let partners: Vec<u32> = l.ranks.iter().map(|r| r.partners_in).collect();
        assert_eq!(partners, vec![2, 3, 4, 3, 2]);
        let sent: u64 = l.ranks.iter().map(|r| r.ghosts_out).sum();
        assert_eq!(sent, 22);
    }

    #[test]
    fn a_grid_of_one_column_is_the_slabs() {
        let mut cloud = Vec::new();
        for k in 0..200u64 {
            let x = (k * 37 % 200) as f64 * 0.1;
            let z = (k * 91 % 200) as f64 * 0.05;
            cloud.push(([x, 0.0, z], 1 + k % 7));
        }
        let slabs = balanced_slabs(&cloud, 0, 4, 1.0);
        let grid = SlabGrid::balanced(&cloud, [0, 2], [4, 1], 1.0);
        assert_eq!(grid.across, slabs);
        assert_eq!(
            loads(&cloud, &grid, 1.0, Neighbourhood::Ball),
            loads(&cloud, &slabs, 1.0, Neighbourhood::Ball)
        );
        let points: Vec<[f64; 3]> = cloud.iter().map(|c| c.0).collect();
        for me in 0..4 {
            let mine: Vec<[f64; 3]> = points
                .iter()
                .copied()
                .filter(|&p| Partition::owner(&slabs, p) == me)
                .collect();
            let xs: Vec<f64> = mine.iter().map(|p| p[0]).collect();
            assert_eq!(
                plan_by(grid.ranks(), me, &mine, |p| grid.ranks_within(p, 1.0)),
                halo_plan(&slabs, me, 1.0, &xs)
            );
        }
    }

    #[test]
    fn a_two_by_two_grid_sends_corners_to_the_diagonal_rank() {
        // Unit work on a 10 x 10 lattice in x-z: four ranks of 25.
        let mut cloud = Vec::new();
        for i in 0..10 {
            for k in 0..10 {
                cloud.push(([i as f64 + 0.5, 0.0, k as f64 + 0.5], 1));
            }
        }
        let grid = SlabGrid::balanced(&cloud, [0, 2], [2, 2], 16.0);
        assert_eq!(grid.ranks(), 4);
        let l = loads(&cloud, &grid, 1.2, Neighbourhood::Ball);
        // A rank's box is 5 x 5; the particles within 1.2 of another box:
        // its row and column next to the faces (5 + 5 - 1 = 9 particles),
        // of which 5 go across x, 5 across z and 1 (the corner) diagonally.
        for r in &l.ranks {
            assert_eq!((r.owned, r.work), (25, 25));
            assert_eq!(r.ghosts_in, 11);
            assert_eq!(r.partners_in, 3);
        }
        assert_eq!(grid.owner(&[0.5, 0.0, 9.5]), 1);
        assert_eq!(
            grid.ranks_within(&[4.5, 0.0, 4.5], 1.2).collect::<Vec<_>>(),
            vec![0, 1, 2, 3]
        );
    }

    #[test]
    fn thread_blocks_of_unequal_rows() {
        assert_eq!(thread_imbalance(&[5; 100], 1), 1.0);
        assert_eq!(thread_imbalance(&[5; 100], 4), 1.0);
        // One heavy row among light ones: its block cannot be split.
        let mut rows = vec![1u64; 99];
        rows.push(301);
        // Weights (cost + 1) 2 x 99 and 302, total 500: block 1 closes at
        // 126 (row 62), block 2 only at the heavy row, so rows 63..100 hold
        // 36 + 301 = 337 of the 400, against a mean of 100 for 4 threads.
        assert_eq!(thread_imbalance(&rows, 4), 3.37);
    }
}
