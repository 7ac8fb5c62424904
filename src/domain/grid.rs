//! Slabs on two axes: the ranks are cut into columns across one axis, and
//! each column into slabs of its own across a second axis, each balanced by
//! the work inside its column. One column is the plain slabs of `slabs.rs`
//! (the same owners, ghosts and partners, so the same messages).
//!
//! Why this and not recursive bisection: a slab's ghosts per owned particle
//! grow as 1 / its width, so thin slabs of a wide, flat impact carry more
//! ghosts than owned particles long before hundreds of ranks; columns cut
//! that by the square root of the rank count and keep every query a pair of
//! binary searches and the balance two one-dimensional histograms
//! (docs/scaling.md measures both layouts on the impact's particles).

use super::slabs::{Slabs, WorkHistogram};
use super::Domain;
use nalgebra::SVector;
use std::ops::Range;

/// Rank `column * per_column + k` owns slab k of column `column`: the points
/// with `across.faces[column] <= x[across.axis] < across.faces[column + 1]`
/// and `within[column].faces[k] <= x[within axis] < within[column].faces[k + 1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct SlabGrid {
    pub across: Slabs,
    /// One set of slabs per column, all across the same axis and with the
    /// same number of slabs.
    pub within: Vec<Slabs>,
}

impl SlabGrid {
    /// Plain slabs: one column per slab, each column one slab (the second
    /// axis is never cut).
    pub fn slabs(across: Slabs, second_axis: usize) -> Self {
        let within = vec![Slabs::single(second_axis); across.ranks()];
        Self { across, within }
    }

    /// Everything on one rank.
    pub fn single(axis: usize, second_axis: usize) -> Self {
        Self::slabs(Slabs::single(axis), second_axis)
    }

    /// Columns from `across`, each cut into `per_column` slabs that split
    /// its histogram (`column_work[c]`, along the second axis) evenly.
    pub fn balanced_within(
        across: Slabs,
        column_work: &[WorkHistogram],
        second_axis: usize,
        per_column: usize,
    ) -> Self {
        debug_assert_eq!(column_work.len(), across.ranks());
        let within = column_work
            .iter()
            .map(|h| h.balanced_slabs(second_axis, per_column))
            .collect();
        Self { across, within }
    }

    /// Slabs per column.
    pub fn per_column(&self) -> usize {
        self.within.first().map_or(1, Slabs::ranks)
    }

    /// [columns, slabs per column].
    pub fn shape(&self) -> [usize; 2] {
        [self.across.ranks(), self.per_column()]
    }

    pub fn ranks(&self) -> usize {
        self.across.ranks() * self.per_column()
    }

    /// The axis the columns' slabs are cut across.
    pub fn second_axis(&self) -> usize {
        self.within.first().map_or(self.across.axis, |s| s.axis)
    }

    /// The rank that owns the point `x` (its coordinates, at least up to
    /// both axes).
    pub fn owner(&self, x: &[f64]) -> usize {
        let c = self.across.owner(x[self.across.axis]);
        let within = &self.within[c];
        c * self.per_column() + within.owner(x[within.axis])
    }

    /// Every rank whose box, widened by `width` on every side, holds `x`
    /// (the owner included), ascending.
    pub fn ranks_within(&self, x: &[f64], width: f64) -> impl Iterator<Item = usize> + '_ {
        let per = self.per_column();
        let (first, second) = (x[self.across.axis], x[self.second_axis()]);
        self.across
            .ranks_within(first, width)
            .flat_map(move |c| self.within[c].ranks_within(second, width).map(move |k| c * per + k))
    }

    /// The faces of rank r's box: (column range across the first axis, slab
    /// range across the second).
    pub fn extent(&self, rank: usize) -> ([f64; 2], [f64; 2]) {
        let per = self.per_column();
        let (c, k) = (rank / per, rank % per);
        let w = &self.within[c];
        (
            [self.across.faces[c], self.across.faces[c + 1]],
            [w.faces[k], w.faces[k + 1]],
        )
    }

    /// The ranks other than `me` whose box, widened by `width` on every
    /// side, overlaps `me`'s box (closed ends): a superset of those that trade
    /// ghosts within `width` or particles that moved less than `width`.
    /// Symmetric, so both sides of every message expect it. Ascending.
    pub fn partners(&self, me: usize, width: f64) -> Vec<usize> {
        let overlap = |a: [f64; 2], b: [f64; 2]| a[0] - width <= b[1] && b[0] - width <= a[1];
        let (mine_across, mine_within) = self.extent(me);
        (0..self.ranks())
            .filter(|&r| {
                let (across, within) = self.extent(r);
                r != me && overlap(across, mine_across) && overlap(within, mine_within)
            })
            .collect()
    }

    /// The column ranks of column c.
    pub fn column_ranks(&self, c: usize) -> Range<usize> {
        let per = self.per_column();
        c * per..(c + 1) * per
    }

    /// Work per rank if each bin's work goes to the owner of the bin's
    /// centre: `column_work[c]` is column c's histogram along the second
    /// axis (plain slabs: the one histogram along the first axis).
    pub fn work_per_rank(&self, across_work: &WorkHistogram, column_work: &[WorkHistogram]) -> Vec<u64> {
        if self.per_column() == 1 {
            return self.across.work_per_rank(across_work);
        }
        self.within
            .iter()
            .zip(column_work)
            .flat_map(|(w, h)| w.work_per_rank(h))
            .collect()
    }
}

/// The grid of `shape` that shares the points' work evenly: the columns
/// split the histogram across `axes[0]` summed over the ranks, then each
/// column's slabs split that column's own histogram across `axes[1]`.
/// `span[k]` is the box's range along `axes[k]`; the bins are those of
/// `WorkHistogram::for_faces`. Integer sums, so every rank computes the same
/// faces whichever rank holds which point. Also returns the work each rank
/// would get (the bins' work by the owners of their centres). Collective:
/// every rank calls it with its own points.
pub fn balanced_grid<const D: usize>(
    domain: &Domain,
    shape: [usize; 2],
    axes: [usize; 2],
    span: [[f64; 2]; 2],
    halo_width: f64,
    points: &[SVector<f64, D>],
    work: &[u64],
) -> (SlabGrid, Vec<u64>) {
    let [columns, per_column] = shape;
    let histogram = |k: usize| WorkHistogram::for_faces(span[k][0], span[k][1], halo_width);
    let mut across = histogram(0);
    for (x, &w) in points.iter().zip(work) {
        across.add(x[axes[0]], w);
    }
    if domain.size == 1 {
        let total = across.work.iter().sum();
        return (SlabGrid::single(axes[0], axes[1]), vec![total]);
    }
    let across = WorkHistogram {
        work: domain.global_sum_u64_vec(&across.work),
        ..across
    };
    let column_faces = across.balanced_slabs(axes[0], columns);
    if per_column == 1 {
        let grid = SlabGrid::slabs(column_faces, axes[1]);
        let per_rank = grid.work_per_rank(&across, &[]);
        return (grid, per_rank);
    }
    // Every column's histogram along the second axis, in one sum.
    let within = histogram(1);
    let bins = within.work.len();
    let mut flat = vec![0u64; columns * bins];
    for (x, &w) in points.iter().zip(work) {
        flat[column_faces.owner(x[axes[0]]) * bins + within.bin(x[axes[1]])] += w;
    }
    let column_work: Vec<WorkHistogram> = domain
        .global_sum_u64_vec(&flat)
        .chunks_exact(bins)
        .map(|w| WorkHistogram {
            work: w.to_vec(),
            ..within.clone()
        })
        .collect();
    let grid = SlabGrid::balanced_within(column_faces, &column_work, axes[1], per_column);
    let per_rank = grid.work_per_rank(&across, &column_work);
    (grid, per_rank)
}

/// The shape [columns, slabs per column] for `ranks` ranks and the scene's
/// `decomposition.slabs_per_column` (1: plain slabs; 0: the most nearly
/// square, at least as many columns as slabs per column). `None` when it
/// does not divide `ranks`.
pub fn grid_shape(ranks: usize, slabs_per_column: usize) -> Option<[usize; 2]> {
    let ranks = ranks.max(1);
    if slabs_per_column == 0 {
        let per = (1..=ranks)
            .filter(|&d| ranks.is_multiple_of(d) && d * d <= ranks)
            .max()
            .unwrap_or(1);
        return Some([ranks / per, per]);
    }
    ranks
        .is_multiple_of(slabs_per_column)
        .then(|| [ranks / slabs_per_column, slabs_per_column])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2 x 2 grid: columns split at x = 0, column 0's slabs at z = 5,
    /// column 1's at z = -5.
    fn two_by_two() -> SlabGrid {
        SlabGrid {
            across: Slabs::from_inner_faces(0, &[0.0]),
            within: vec![Slabs::from_inner_faces(2, &[5.0]), Slabs::from_inner_faces(2, &[-5.0])],
        }
    }

    #[test]
    fn owner_takes_the_column_then_its_own_slab() {
        let g = two_by_two();
        assert_eq!(g.ranks(), 4);
        assert_eq!(g.owner(&[-1.0, 0.0, 0.0]), 0);
        assert_eq!(g.owner(&[-1.0, 9.0, 5.0]), 1);
        assert_eq!(g.owner(&[1.0, 0.0, -6.0]), 2);
        assert_eq!(g.owner(&[1.0, 0.0, 0.0]), 3);
    }

    #[test]
    fn ranks_within_reach_across_both_faces() {
        let g = two_by_two();
        // Near x = 0 and z = 5 in column 0: ranks 0, 1, and across x in
        // column 1 (its face at z = -5 is 10 away): rank 3 only.
        let near: Vec<usize> = g.ranks_within(&[-0.5, 0.0, 4.5], 1.0).collect();
        assert_eq!(near, vec![0, 1, 3]);
        // Far from every face: the owner alone.
        let alone: Vec<usize> = g.ranks_within(&[-20.0, 0.0, 20.0], 1.0).collect();
        assert_eq!(alone, vec![1]);
    }

    #[test]
    fn partners_are_the_overlapping_widened_boxes_and_symmetric() {
        let g = two_by_two();
        for width in [0.5, 4.0, 9.9, 10.0, 20.0] {
            for me in 0..4 {
                for r in g.partners(me, width) {
                    assert!(g.partners(r, width).contains(&me), "{me} {r} at {width}");
                }
            }
        }
        // Rank 0 (x < 0, z < 5) and rank 2 (x >= 0, z < -5) touch at x = 0.
        assert_eq!(g.partners(0, 0.5), vec![1, 2, 3]);
        // Rank 1 (x < 0, z >= 5) and rank 2 (x >= 0, z < -5) are 10 apart in z.
        assert_eq!(g.partners(1, 9.9), vec![0, 3]);
        assert_eq!(g.partners(1, 10.0), vec![0, 2, 3]);
    }

    #[test]
    fn one_column_is_the_plain_slabs() {
        let s = Slabs::from_inner_faces(0, &[0.0, 2.0, 10.0]);
        let g = SlabGrid::slabs(s.clone(), 2);
        for x in [-3.0, 0.0, 1.9, 2.5, 11.0] {
            let p = [x, 0.0, 7.0];
            assert_eq!(g.owner(&p), s.owner(x));
            assert_eq!(
                g.ranks_within(&p, 2.5).collect::<Vec<_>>(),
                s.ranks_within(x, 2.5).collect::<Vec<_>>()
            );
        }
        for me in 0..4 {
            assert_eq!(g.partners(me, 2.5), s.partners(me, 2.5));
        }
    }

    #[test]
    fn shapes_divide_the_ranks() {
        assert_eq!(grid_shape(16, 0), Some([4, 4]));
        assert_eq!(grid_shape(8, 0), Some([4, 2]));
        assert_eq!(grid_shape(7, 0), Some([7, 1]));
        assert_eq!(grid_shape(1, 0), Some([1, 1]));
        assert_eq!(grid_shape(12, 1), Some([12, 1]));
        assert_eq!(grid_shape(12, 3), Some([4, 3]));
        assert_eq!(grid_shape(12, 12), Some([1, 12]));
        assert_eq!(grid_shape(12, 5), None);
    }
}
