//! Where a drop goes: stretched (area or volume kept), then shifted to its
//! centre, against the previous drop, or onto the wall. Each rank moves its
//! part of a drop (`part.rs`); the centroid and extents are the whole drop's.

use super::part::Part;
use crate::domain::Domain;
use crate::scene::schema::{Drop, Placement, Scene};
use nalgebra::SVector;

/// Stretch a drop's points about their centroid by `factor` along x and by
/// factor^(-1/(D-1)) along the other axes: the area (2D) or volume (3D) is
/// kept. Each rank stretches its part (collective: the centroid).
pub fn stretched<const D: usize>(points: &Part<D>, factor: f64, domain: &Domain) -> Part<D> {
    let c = points.centroid(domain);
    let across = factor.powf(-1.0 / (D as f64 - 1.0));
    points.map(|p| {
        let mut q = p - c;
        q[0] *= factor;
        for d in 1..D {
            q[d] *= across;
        }
        c + q
    })
}

/// Drop `drop`'s points (already stretched) moved to their place; `previous`
/// is the placed drop before it (for `touch_previous`). Collective.
pub fn placed<const D: usize>(
    scene: &Scene,
    drop: &Drop,
    points: &Part<D>,
    previous: Option<&Part<D>>,
    domain: &Domain,
) -> Part<D> {
    let center = SVector::<f64, D>::from_iterator(drop.center.iter().copied());
    let shift = match drop.place {
        Placement::Center => center - points.centroid(domain),
        Placement::TouchPrevious => {
            let previous = previous.expect("validated: touch_previous is not the first drop");
            let gap = drop.gap.unwrap_or(drop.spacing);
            let mut s = center - points.centroid(domain);
            s[0] = previous.extent(domain, 0).1 + gap - points.extent(domain, 0).0;
            s
        }
        Placement::OnWall => {
            let wall = scene.wall.as_ref().expect("validated: on_wall has a wall");
            let gap = drop.gap.unwrap_or(wall.range);
            let mut s = center - points.centroid(domain);
            s[1] = wall.y + gap - points.extent(domain, 1).0;
            s
        }
    };
    points.map(|p| p + shift)
}
