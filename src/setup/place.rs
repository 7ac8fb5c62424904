//! Where a drop goes: stretched (area or volume kept), then shifted to its
//! centre, against the previous drop, or onto the wall.

use crate::scene::init::{centroid, extent};
use crate::scene::schema::{Drop, Placement, Scene};
use nalgebra::SVector;

/// Stretch points about their centroid by `factor` along x and by
/// factor^(-1/(D-1)) along the other axes: the area (2D) or volume (3D) is kept.
pub fn stretched<const D: usize>(points: &[SVector<f64, D>], factor: f64) -> Vec<SVector<f64, D>> {
    let c = centroid(points);
    let across = factor.powf(-1.0 / (D as f64 - 1.0));
    points
        .iter()
        .map(|p| {
            let mut q = p - c;
            q[0] *= factor;
            for d in 1..D {
                q[d] *= across;
            }
            c + q
        })
        .collect()
}

/// Drop `drop`'s points (already stretched) moved to their place; `previous`
/// is the placed drop before it (for `touch_previous`).
pub fn placed<const D: usize>(
    scene: &Scene,
    drop: &Drop,
    points: &[SVector<f64, D>],
    previous: Option<&[SVector<f64, D>]>,
) -> Vec<SVector<f64, D>> {
    let center = SVector::<f64, D>::from_iterator(drop.center.iter().copied());
    let shift = match drop.place {
        Placement::Center => center - centroid(points),
        Placement::TouchPrevious => {
            let previous = previous.expect("validated: touch_previous is not the first drop");
            let gap = drop.gap.unwrap_or(drop.spacing);
            let mut s = center - centroid(points);
            s[0] = extent(previous, 0).1 + gap - extent(points, 0).0;
            s
        }
        Placement::OnWall => {
            let wall = scene.wall.as_ref().expect("validated: on_wall has a wall");
            let gap = drop.gap.unwrap_or(wall.range);
            let mut s = center - centroid(points);
            s[1] = wall.y + gap - extent(points, 1).0;
            s
        }
    };
    points.iter().map(|p| p + shift).collect()
}
