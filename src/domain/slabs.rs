//! Slab geometry: which rank owns a position, which ranks need it as a
//! ghost, and where the faces go to even out the work. Pure functions of
//! numbers, so the halo plan can be tested without MPI.

use std::ops::Range;

/// Slabs along one axis: rank r owns `faces[r] <= x[axis] < faces[r + 1]`.
/// The outer faces are -inf and +inf, so every position has an owner; a slab
/// of zero width (two equal faces) is an empty rank, which is legal.
#[derive(Clone, Debug, PartialEq)]
pub struct Slabs {
    pub axis: usize,
    pub faces: Vec<f64>,
}

impl Slabs {
    /// `ranks` slabs with the given inner faces (ranks - 1 of them, ascending).
    pub fn from_inner_faces(axis: usize, inner: &[f64]) -> Self {
        let mut faces = Vec::with_capacity(inner.len() + 2);
        faces.push(f64::NEG_INFINITY);
        faces.extend_from_slice(inner);
        faces.push(f64::INFINITY);
        debug_assert!(faces.windows(2).all(|w| w[0] <= w[1]), "faces ascend");
        Self { axis, faces }
    }

    /// One slab holding everything (one rank).
    pub fn single(axis: usize) -> Self {
        Self::from_inner_faces(axis, &[])
    }

    pub fn ranks(&self) -> usize {
        self.faces.len() - 1
    }

    /// The rank that owns coordinate `x` (along the split axis).
    pub fn owner(&self, x: f64) -> usize {
        let inner = &self.faces[1..self.faces.len() - 1];
        inner.partition_point(|&f| f <= x)
    }

    /// The ranks whose slab, widened by `width` on both sides, contains `x`:
    /// those that may have an owned particle within `width` of a particle at
    /// `x`. Includes the owner itself. A slab thinner than `width` does not
    /// stop the search: every overlapping rank is in the range.
    pub fn ranks_within(&self, x: f64, width: f64) -> Range<usize> {
        let n = self.ranks();
        // r is in when faces[r] - width <= x and x < faces[r + 1] + width.
        let first = self.faces[1..].partition_point(|&f| f + width <= x);
        let end = self.faces[..n].partition_point(|&f| f - width <= x);
        first..end.max(first)
    }

    /// The ranks other than `me` whose slab, widened by `width`, overlaps
    /// `me`'s slab (closed ends: a superset of those that trade
    /// ghosts within `width`, or particles that moved less than `width`).
    /// Symmetric: r is `me`'s partner exactly when `me` is r's, so both sides
    /// of every message expect it. Ascending.
    pub fn partners(&self, me: usize, width: f64) -> Vec<usize> {
        let (lo, hi) = (self.faces[me], self.faces[me + 1]);
        (0..self.ranks())
            .filter(|&r| r != me && self.faces[r] - width <= hi && lo - width <= self.faces[r + 1])
            .collect()
    }

    /// Work per rank if each bin's work goes to the owner of the bin's centre.
    pub fn work_per_rank(&self, histogram: &WorkHistogram) -> Vec<u64> {
        let mut work = vec![0u64; self.ranks()];
        for (b, &w) in histogram.work.iter().enumerate() {
            work[self.owner(histogram.center(b))] += w;
        }
        work
    }
}

/// Work summed into bins along the split axis: bin b covers
/// [lo + b width, lo + (b + 1) width).
#[derive(Clone, Debug, PartialEq)]
pub struct WorkHistogram {
    pub lo: f64,
    pub width: f64,
    pub work: Vec<u64>,
}

impl WorkHistogram {
    pub fn new(lo: f64, hi: f64, width: f64) -> Self {
        let bins = (((hi - lo) / width).ceil() as usize).max(1);
        Self {
            lo,
            width,
            work: vec![0; bins],
        }
    }

    /// Bins for placing slab faces: 1/32 of the halo width, so that a face
    /// can sit within a few percent of a slab's work of the balanced place
    /// (bins of half the halo width left a 3D ball 14 % out of balance),
    /// but at most 2^16 bins over the box.
    pub fn for_faces(lo: f64, hi: f64, halo_width: f64) -> Self {
        let width = (halo_width / 32.0).max((hi - lo) / 65536.0);
        Self::new(lo, hi, width)
    }

    /// The bin of coordinate x (clamped to the first and last bin).
    pub fn bin(&self, x: f64) -> usize {
        let b = ((x - self.lo) / self.width).floor();
        if b <= 0.0 {
            0
        } else {
            (b as usize).min(self.work.len() - 1)
        }
    }

    pub fn add(&mut self, x: f64, work: u64) {
        let b = self.bin(x);
        self.work[b] += work;
    }

    pub fn center(&self, b: usize) -> f64 {
        self.lo + (b as f64 + 0.5) * self.width
    }

    /// Faces at bin edges that split the summed work into `ranks` nearly
    /// equal parts: face k sits after the first bin where the running sum
    /// reaches k/ranks of the total. Integer arithmetic, so every rank that
    /// holds the same histogram computes the same faces.
    pub fn balanced_slabs(&self, axis: usize, ranks: usize) -> Slabs {
        let total: u128 = self.work.iter().map(|&w| w as u128).sum();
        let mut inner = Vec::with_capacity(ranks.saturating_sub(1));
        if total == 0 {
            let span = self.width * self.work.len() as f64;
            for k in 1..ranks {
                inner.push(self.lo + span * k as f64 / ranks as f64);
            }
            return Slabs::from_inner_faces(axis, &inner);
        }
        let mut running: u128 = 0;
        let mut b = 0usize;
        for k in 1..ranks as u128 {
            while b < self.work.len() && running * (ranks as u128) < k * total {
                running += self.work[b] as u128;
                b += 1;
            }
            inner.push(self.lo + b as f64 * self.width);
        }
        Slabs::from_inner_faces(axis, &inner)
    }
}

/// max/mean of a work list (1 when perfectly even; 0 work counts as even).
pub fn imbalance(work: &[u64]) -> f64 {
    let total: u64 = work.iter().sum();
    if total == 0 || work.is_empty() {
        return 1.0;
    }
    let mean = total as f64 / work.len() as f64;
    *work.iter().max().expect("not empty") as f64 / mean
}

/// The file rows rank r writes when n particles are shared among `ranks`
/// writers in global-id order: ids [r n / ranks, (r + 1) n / ranks).
pub fn id_block(n: u64, ranks: usize, r: usize) -> Range<u64> {
    let start = |k: usize| ((k as u128 * n as u128) / ranks as u128) as u64;
    start(r)..start(r + 1)
}

/// The writer of global id `id` under `id_block`.
pub fn id_block_owner(n: u64, ranks: usize, id: u64) -> usize {
    // The largest r with start(r) <= id; start is monotone.
    let (mut lo, mut hi) = (0usize, ranks);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if id_block(n, ranks, mid).start <= id {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn owner_follows_faces_and_skips_empty_slabs() {
        let s = Slabs::from_inner_faces(0, &[0.0, 10.0, 10.0, 20.0]);
        assert_eq!(s.ranks(), 5);
        assert_eq!(s.owner(-5.0), 0);
        assert_eq!(s.owner(0.0), 1);
        assert_eq!(s.owner(9.999), 1);
        // Rank 2 is [10, 10): empty. 10 belongs to rank 3.
        assert_eq!(s.owner(10.0), 3);
        assert_eq!(s.owner(25.0), 4);
    }

    #[test]
    fn halo_reaches_every_rank_a_thin_slab_spans() {
        // Slabs 1 and 2 are 2 wide, thinner than the halo width 5.
        let s = Slabs::from_inner_faces(0, &[0.0, 2.0, 4.0, 20.0]);
        assert_eq!(s.ranks_within(4.5, 5.0), 0..4);
        assert_eq!(s.ranks_within(-6.0, 5.0), 0..1);
        assert_eq!(s.ranks_within(-4.0, 5.0), 0..2);
        assert_eq!(s.ranks_within(24.9, 5.0), 3..5);
        assert_eq!(s.ranks_within(25.5, 5.0), 4..5);
        assert_eq!(s.ranks_within(15.5, 5.0), 3..5);
        assert_eq!(s.ranks_within(14.0, 5.0), 3..4);
    }

    #[test]
    fn balanced_faces_split_the_work_evenly() {
        let mut h = WorkHistogram::new(0.0, 100.0, 1.0);
        for b in 0..100 {
            h.add(b as f64 + 0.5, 10);
        }
        let s = h.balanced_slabs(0, 4);
        assert_eq!(s.faces[1..4], [25.0, 50.0, 75.0]);
        assert_eq!(s.work_per_rank(&h), vec![250; 4]);
        assert_eq!(imbalance(&s.work_per_rank(&h)), 1.0);
        // All the work in one bin: one rank takes it, the others are empty.
        let mut one = WorkHistogram::new(0.0, 100.0, 1.0);
        one.add(40.2, 1000);
        let s = one.balanced_slabs(0, 3);
        assert_eq!(s.work_per_rank(&one).iter().sum::<u64>(), 1000);
        assert_eq!(imbalance(&s.work_per_rank(&one)), 3.0);
    }

    #[test]
    fn id_blocks_cover_every_id_once() {
        for ranks in 1..6 {
            for n in [0u64, 1, 7, 100] {
                let mut next = 0;
                for r in 0..ranks {
                    let b = id_block(n, ranks, r);
                    assert_eq!(b.start, next);
                    next = b.end;
                    for id in b {
                        assert_eq!(id_block_owner(n, ranks, id), r);
                    }
                }
                assert_eq!(next, n);
            }
        }
    }
}
