//! A drop's points spread over the ranks: each rank holds one id block
//! (`domain::slabs::id_block`) of the drop's points, in index order, so the
//! start-up holds N/P points per rank instead of N. The collective
//! operations give what the whole set would give on one process, to the
//! bit: the centroid is summed in index order through the ranks in turn
//! (`Domain::in_rank_order`), extents are global minima and maxima, and a
//! check names the lowest index that fails, as a search of the whole set
//! would.

use super::bounds::Bounds;
use crate::domain::slabs::{id_block, id_block_owner};
use crate::domain::Domain;
use crate::scene::init::centroid;
use nalgebra::SVector;

/// This rank's id block of a drop's `n` points.
#[derive(Clone, Debug, PartialEq)]
pub struct Part<const D: usize> {
    /// The drop's index of `points[0]`.
    pub first: usize,
    /// The drop's point count (all ranks).
    pub n: usize,
    pub points: Vec<SVector<f64, D>>,
}

impl<const D: usize> Part<D> {
    /// All `points` on one process (a serial domain).
    pub fn whole(points: Vec<SVector<f64, D>>) -> Self {
        Self {
            first: 0,
            n: points.len(),
            points,
        }
    }

    /// This rank's block of `n` points, visited by `points(keep)`, which
    /// calls `keep(index, x)` for every point in index order (the points
    /// outside the block are not stored).
    pub fn of_block(domain: &Domain, n: usize, points: impl FnOnce(&mut dyn FnMut(usize, SVector<f64, D>))) -> Self {
        let block = block_of(domain, n);
        let mut kept = Vec::with_capacity(block.len());
        points(&mut |k, x| {
            if block.contains(&k) {
                kept.push(x);
            }
        });
        Self {
            first: block.start,
            n,
            points: kept,
        }
    }

    /// The same block with every point mapped.
    pub fn map(&self, f: impl Fn(&SVector<f64, D>) -> SVector<f64, D>) -> Self {
        Self {
            first: self.first,
            n: self.n,
            points: self.points.iter().map(f).collect(),
        }
    }

    /// The centroid of all n points, as `scene::init::centroid` of the whole
    /// set gives it (collective).
    pub fn centroid(&self, domain: &Domain) -> SVector<f64, D> {
        if domain.size == 1 {
            return centroid(&self.points);
        }
        let sum = domain.in_rank_order(vec![0.0; D], |carry| {
            let mut c = SVector::<f64, D>::from_column_slice(carry);
            for p in &self.points {
                c += p;
            }
            carry.copy_from_slice(c.as_slice());
        });
        SVector::<f64, D>::from_column_slice(&sum) / self.n.max(1) as f64
    }

    /// The smallest and largest coordinate of all n points along `axis`
    /// (collective; exact).
    pub fn extent(&self, domain: &Domain, axis: usize) -> (f64, f64) {
        let (lo, hi) = crate::scene::init::extent(&self.points, axis);
        (domain.global_min(lo), domain.global_max(hi))
    }

    /// The bounding box of all n points (collective; exact).
    pub fn bounds(&self, domain: &Domain) -> Bounds<D> {
        let mut lo = SVector::<f64, D>::repeat(f64::INFINITY);
        let mut hi = SVector::<f64, D>::repeat(f64::NEG_INFINITY);
        for p in &self.points {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let mut both = [0.0f64; 6];
        for d in 0..D {
            both[d] = -lo[d];
            both[3 + d] = hi[d];
        }
        let both = domain.global_max_array(both);
        Bounds::new(SVector::from_fn(|d, _| -both[d]), SVector::from_fn(|d, _| both[3 + d]))
    }

    /// The lowest index of all n points whose point fails `ok`, with the
    /// point, on every rank (collective); None when all pass.
    pub fn first_failure(
        &self,
        domain: &Domain,
        ok: impl Fn(&SVector<f64, D>) -> bool,
    ) -> Option<(usize, SVector<f64, D>)> {
        let local = self.points.iter().position(|x| !ok(x)).map(|k| self.first + k);
        if domain.size == 1 {
            return local.map(|k| (k, self.points[k]));
        }
        // Indices are below 2^53: exact as f64.
        let least = domain.global_min(local.map_or(f64::INFINITY, |k| k as f64));
        if least.is_infinite() {
            return None;
        }
        let k = least as usize;
        let owner = id_block_owner(self.n as u64, domain.size as usize, k as u64);
        let mut x = [0.0f64; D];
        if owner == domain.rank as usize {
            x.copy_from_slice(self.points[k - self.first].as_slice());
        }
        domain.broadcast_f64(owner, &mut x);
        Some((k, SVector::from_column_slice(&x)))
    }
}

/// This rank's id block of `n` items, as indices.
pub fn block_of(domain: &Domain, n: usize) -> std::ops::Range<usize> {
    let b = id_block(n as u64, domain.size as usize, domain.rank as usize);
    b.start as usize..b.end as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_serial_part_is_the_whole_set() {
        let points: Vec<SVector<f64, 2>> = (0..7)
            .map(|k| SVector::<f64, 2>::new(k as f64 * 0.3, -(k as f64)))
            .collect();
        let domain = Domain::serial();
        let part = Part::of_block(&domain, points.len(), |keep| {
            for (k, x) in points.iter().enumerate() {
                keep(k, *x);
            }
        });
        assert_eq!(part, Part::whole(points.clone()));
        assert_eq!(part.centroid(&domain), centroid(&points));
        assert_eq!(part.extent(&domain, 1), (-6.0, 0.0));
        assert_eq!(part.bounds(&domain), Bounds::around(&points));
        assert_eq!(part.first_failure(&domain, |x| x[1] > -2.5), Some((3, points[3])));
        assert_eq!(part.first_failure(&domain, |_| true), None);
    }
}
