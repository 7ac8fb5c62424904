//! Initial geometry: lattice drops, placement, and their particle counts.

use super::schema::{Drop, Shape};
use crate::kernel::{w_of, KernelShape};
use nalgebra::SVector;

/// Density sum rho = m sum_k W(|k| s, h) of an infinite square (cubic) lattice
/// of spacing s, self term included (docs/model.md §23: 1.0024/s^2 at s 0.8, h 2.5).
pub fn lattice_density(dimension: usize, spacing: f64, h: f64, mass: f64, shape: KernelShape) -> f64 {
    let reach = (h / spacing).ceil() as i64;
    let mut sum = 0.0;
    let w = |r: f64| w_of(shape, dimension, r, h);
    let z_reach = if dimension == 3 { reach } else { 0 };
    for kz in -z_reach..=z_reach {
        for ky in -reach..=reach {
            for kx in -reach..=reach {
                let r = spacing * ((kx * kx + ky * ky + kz * kz) as f64).sqrt();
                sum += w(r);
            }
        }
    }
    mass * sum
}

/// Lattice points of a drop, centred on the origin, in a fixed order (x
/// fastest), so that global ids are reproducible.
pub fn drop_lattice<const D: usize>(drop: &Drop) -> Vec<SVector<f64, D>> {
    let mut points = Vec::new();
    for_each_lattice_point::<D>(drop, &mut |_, x| points.push(x));
    points
}

/// `each(k, x)` for the k-th lattice point x of a drop, in `drop_lattice`'s
/// order, without storing the points: a rank of a large run keeps only
/// its block (`setup::part`).
pub fn for_each_lattice_point<const D: usize>(drop: &Drop, each: &mut dyn FnMut(usize, SVector<f64, D>)) {
    let s = drop.spacing;
    let mut k = 0;
    match drop.shape {
        Shape::Block => {
            let n = drop.n.as_ref().expect("validated: a block has n");
            let total: usize = n.iter().product();
            for flat in 0..total {
                let mut rest = flat;
                let mut x = SVector::<f64, D>::zeros();
                for d in 0..D {
                    let c = rest % n[d];
                    rest /= n[d];
                    x[d] = (c as f64 - 0.5 * (n[d] as f64 - 1.0)) * s;
                }
                each(k, x);
                k += 1;
            }
        }
        Shape::Disk => {
            let radius = 0.5 * drop.diameter.expect("validated: a disk has a diameter");
            // Lattice points at half-integer offsets, symmetric about the centre.
            let reach = (radius / s).ceil() as i64 + 1;
            let side = (2 * reach) as usize;
            let total = side.pow(D as u32);
            for flat in 0..total {
                let mut rest = flat;
                let mut x = SVector::<f64, D>::zeros();
                for d in 0..D {
                    let c = (rest % side) as i64 - reach;
                    rest /= side;
                    x[d] = (c as f64 + 0.5) * s;
                }
                if x.norm() <= radius {
                    each(k, x);
                    k += 1;
                }
            }
        }
    }
}

/// Number of particles of a drop (without generating it for blocks).
pub fn drop_particle_count(dimension: usize, drop: &Drop) -> usize {
    match (drop.shape, dimension) {
        (Shape::Block, _) => drop.n.as_ref().map(|n| n.iter().product()).unwrap_or(0),
        (Shape::Disk, 2) => lattice_count::<2>(drop),
        (Shape::Disk, _) => lattice_count::<3>(drop),
    }
}

fn lattice_count<const D: usize>(drop: &Drop) -> usize {
    let mut n = 0;
    for_each_lattice_point::<D>(drop, &mut |_, _| n += 1);
    n
}

/// Centre of mass of equal-mass points.
pub fn centroid<const D: usize>(points: &[SVector<f64, D>]) -> SVector<f64, D> {
    let mut c = SVector::<f64, D>::zeros();
    for p in points {
        c += p;
    }
    c / points.len().max(1) as f64
}

/// Smallest and largest coordinate of the points along `axis`.
pub fn extent<const D: usize>(points: &[SVector<f64, D>], axis: usize) -> (f64, f64) {
    points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
        (lo.min(p[axis]), hi.max(p[axis]))
    })
}
