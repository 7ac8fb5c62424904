//! A scaling model from the real code (issue 16, docs/scaling.md): the
//! particles of a 3D impact at its maximum spread, scaled up to millions of
//! particles (`lattice`), with the work of each particle (one plus its
//! neighbour-list entries, `counts`), are split among ranks by the solver's
//! own slab code (`WorkHistogram::balanced_slabs`, `halo_plan`) and by a
//! slab grid on two axes made of the same pieces (`decompose`); the loads
//! per rank and costs measured on this machine give a predicted time per
//! step and efficiency (`cost`). Pure: no MPI and no files (the
//! `dropmpi-scaling` binary reads the snapshot and writes the tables).

pub mod advice;
pub mod cost;
pub mod counts;
pub mod decompose;
pub mod lattice;

use counts::{CountGrid, PointCells};
use decompose::Cloud;
use lattice::{Parents, Scaling};

/// The radii of the neighbour lists (cutoffs plus the skin): the fluid
/// neighbours of a row lie within `fluid`, its wall neighbours within `wall`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ListRadii {
    pub fluid: f64,
    pub wall: Option<f64>,
}

/// How the fluid neighbours of the scaled particles are counted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Counting {
    /// Distance by distance (the run's own particles, small factors).
    Exact,
    /// From cell counts (`CountGrid`), this many cells per radius.
    Estimated(i64),
}

/// The work of every child, in the order of `Scaling::for_each`, as
/// `Simulation::particle_work` counts it: a fluid particle 1 plus its list
/// entries (fluid neighbours within `radii.fluid`, wall particles within
/// `radii.wall`), a wall particle 1. The wall entries are always exact
/// (few, and only near the wall); the fluid ones as `counting` says.
pub fn children_work(parents: &Parents, scaling: &Scaling, radii: ListRadii, counting: Counting) -> Vec<u16> {
    let mut work = Vec::with_capacity(scaling.fluid_count(parents) + scaling.wall_count(parents));
    let saturate = |w: f64| w.round().clamp(1.0, f64::from(u16::MAX)) as u16;
    let walls = radii.wall.filter(|_| !parents.wall.is_empty()).map(|radius| {
        let mut points = Vec::with_capacity(scaling.wall_count(parents));
        scaling.for_each_wall(parents, |p| points.push(p));
        let top = points.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
        (PointCells::new(points, radius), top + radius)
    });
    let wall_entries = |p: [f64; 3]| match &walls {
        Some((cells, reach)) if p[1] < *reach => cells.count_within(p) as f64,
        _ => 0.0,
    };
    match counting {
        Counting::Exact => {
            let mut points = Vec::with_capacity(scaling.fluid_count(parents));
            scaling.for_each_fluid(parents, |p| points.push(p));
            let cells = PointCells::new(points, radii.fluid);
            // Itself is within the radius of itself: not an entry.
            scaling.for_each_fluid(parents, |p| {
                work.push(saturate(cells.count_within(p) as f64 + wall_entries(p)));
            });
        }
        Counting::Estimated(k) => {
            let visit = |f: &mut dyn FnMut([f64; 3])| scaling.for_each_fluid(parents, f);
            let estimates = CountGrid::new(radii.fluid, k, &visit).occupied_estimates();
            scaling.for_each_fluid(parents, |p| {
                work.push(saturate(estimates.at(p) + wall_entries(p)));
            });
        }
    }
    work.resize(work.len() + scaling.wall_count(parents), 1);
    work
}

/// The scaled particles with their work, as a `Cloud`.
pub struct ScaledCloud<'a> {
    pub parents: &'a Parents,
    pub scaling: Scaling,
    pub work: &'a [u16],
}

impl Cloud for ScaledCloud<'_> {
    fn visit(&self, f: &mut dyn FnMut([f64; 3], u64)) {
        let mut k = 0;
        self.scaling.for_each(self.parents, |p, _| {
            f(p, u64::from(self.work[k]));
            k += 1;
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scaling::decompose::{balanced_slabs, loads, Neighbourhood};

    /// A slab of fluid 8 x 4 x 8 at `spacing` on a wall at y = 0 (spacing
    /// 0.5, one row), the fluid's lowest layer at y = 1.
    fn slab_on_a_wall(spacing: f64) -> Parents {
        let mut fluid = Vec::new();
        for i in 0..8 {
            for j in 0..4 {
                for k in 0..8 {
                    fluid.push([i as f64, j as f64, k as f64].map(|v| v * spacing));
                }
            }
        }
        for p in &mut fluid {
            p[1] += 1.0;
        }
        let mut wall = Vec::new();
        for i in -4..20 {
            for k in -4..20 {
                wall.push([0.5 * i as f64, 0.0, 0.5 * k as f64]);
            }
        }
        Parents { fluid, wall }
    }

    #[test]
    fn work_counts_the_fluid_and_wall_neighbours_of_each_row() {
        let parents = slab_on_a_wall(1.0);
        let s = Scaling::about_the_drop(&parents, 1, 1.0, 0.5);
        let radii = ListRadii {
            fluid: 1.1,
            wall: Some(1.2),
        };
        let work = children_work(&parents, &s, radii, Counting::Exact);
        assert_eq!(work.len(), 256 + 576);
        // Fluid (1, 2, 1) (an inner particle of the second layer): itself
        // and 6 neighbours at distance 1, no wall within 1.2 (y = 2): 7.
        let at = |i: usize, j: usize, k: usize| work[i * 32 + j * 8 + k];
        assert_eq!(at(1, 1, 1), 7);
        // Fluid (1, 1, 1) (lowest layer, y = 1): 1 + 5 fluid neighbours,
        // and the wall points within 1.2 of it at y = 0: dx, dz in 0.5
        // steps with dx^2 + dz^2 < 0.44: (0,0), 4 at 0.5 = 5.
        assert_eq!(at(1, 0, 1), 1 + 5 + 5);
        // Walls have no rows.
        assert!(work[256..].iter().all(|&w| w == 1));
    }

    #[test]
    fn the_estimate_follows_the_exact_work_of_a_scaled_slab() {
        // The slab at the 3D impact's spacing 0.83 scaled by 3 (24 x 12 x
        // 24 fluid, 72 x 72 wall), the impact's list radii 5.4 and 1.4. A
        // slab 10 thick is mostly surface, as the impact's film at its
        // maximum spread. On a perfect lattice the estimate (calibrated on
        // a continuum) is 4 % low; what decides the balance, each slab's
        // share of the work, is within 3 % (2 % in the end slabs, where the
        // film's edge is).
        let parents = slab_on_a_wall(0.83);
        let s = Scaling::about_the_drop(&parents, 3, 0.83, 0.5);
        let radii = ListRadii {
            fluid: 5.4,
            wall: Some(1.4),
        };
        let exact = children_work(&parents, &s, radii, Counting::Exact);
        let estimated = children_work(&parents, &s, radii, Counting::Estimated(4));
        assert_eq!(exact.len(), 24 * 12 * 24 + 24 * 24 * 9);
        let total = |w: &[u16]| w.iter().map(|&v| u64::from(v)).sum::<u64>();
        let ratio = total(&estimated) as f64 / total(&exact) as f64;
        assert!((ratio - 0.96).abs() < 0.02, "{ratio}");
        // The particle nearest the fluid's centre: half the film's
        // thickness (5) is about the radius, so nearly the whole ball of
        // 4/3 pi 5.4^3 / 0.83^3 = 1153 lattice points.
        let mut fluid = Vec::new();
        s.for_each_fluid(&parents, |p| fluid.push(p));
        let n = fluid.len() as f64;
        let centre: [f64; 3] = std::array::from_fn(|d| fluid.iter().map(|p| p[d]).sum::<f64>() / n);
        let d2 = |p: &[f64; 3]| (0..3).map(|d| (p[d] - centre[d]).powi(2)).sum::<f64>();
        let inner = (0..fluid.len())
            .min_by(|&a, &b| d2(&fluid[a]).total_cmp(&d2(&fluid[b])))
            .unwrap();
        assert!((1000..=1200).contains(&exact[inner]), "{}", exact[inner]);
        let e = f64::from(estimated[inner]) / f64::from(exact[inner]);
        assert!((e - 0.96).abs() < 0.04, "{e}");
        let cloud = |w| ScaledCloud {
            parents: &parents,
            scaling: s,
            work: w,
        };
        let (e, x) = (cloud(&estimated), cloud(&exact));
        let slabs = balanced_slabs(&x, 0, 4, 5.4);
        let (le, lx) = (
            loads(&e, &slabs, 5.4, Neighbourhood::Ball),
            loads(&x, &slabs, 5.4, Neighbourhood::Ball),
        );
        let (te, tx) = (total(&estimated) as f64, total(&exact) as f64);
        for (a, b) in le.ranks.iter().zip(&lx.ranks) {
            assert_eq!((a.owned, a.ghosts_in), (b.owned, b.ghosts_in));
            let (sa, sb) = (a.work as f64 / te, b.work as f64 / tx);
            assert!((sa / sb - 1.0).abs() < 0.03, "{a:?} {b:?}");
        }
    }
}
