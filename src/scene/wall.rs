//! Wall geometry (staggered rows of fixed particles, docs/model.md §20) and the
//! barrier check of docs/model.md §24 item 2.

use super::schema::WallSection;
use crate::physics::core::HooverCore;
use nalgebra::SVector;

/// Distance between successive wall rows, as a fraction of the spacing.
/// Half a spacing, with each row shifted by half a spacing: this is the
/// reference code's wall, and it reproduces docs/model.md §24's numbers for the
/// paper's wall (barrier 1.46 per particle, largest upward force 2.77).
pub const ROW_GAP_FRACTION: f64 = 0.5;

/// Positions of the wall particles: `rows` rows below the surface y, spaced
/// ROW_GAP_FRACTION * spacing apart, each shifted by half a spacing from the
/// one above (in x and z). Their order is their id order.
pub fn wall_particles<const D: usize>(wall: &WallSection) -> Vec<SVector<f64, D>> {
    let mut out = Vec::new();
    for_each_wall_particle::<D>(wall, |_, x| out.push(x));
    out
}

/// `each(k, x)` for the k-th wall particle of `wall_particles`, in order,
/// without holding them: each rank of the set-up keeps only the ones it
/// needs (its id block and those near its drops' particles).
pub fn for_each_wall_particle<const D: usize>(wall: &WallSection, mut each: impl FnMut(usize, SVector<f64, D>)) {
    let s = wall.spacing;
    let count = |lo: f64, hi: f64| ((hi - lo) / s).floor() as usize + 1;
    let nx = count(wall.x[0], wall.x[1]);
    let nz = if D == 3 {
        wall.z.as_ref().map(|z| count(z[0], z[1])).unwrap_or(1)
    } else {
        1
    };
    let mut k = 0;
    for row in 0..wall.rows {
        let shift = if row % 2 == 1 { 0.5 * s } else { 0.0 };
        for kz in 0..nz {
            for kx in 0..nx {
                let mut x = SVector::<f64, D>::zeros();
                x[0] = wall.x[0] + kx as f64 * s + shift;
                if x[0] > wall.x[1] {
                    continue;
                }
                x[1] = wall.y - row as f64 * s * ROW_GAP_FRACTION;
                if D == 3 {
                    let z = wall.z.as_ref().expect("validated: a 3D wall has z");
                    x[2] = z[0] + kz as f64 * s + shift;
                    if x[2] > z[1] {
                        continue;
                    }
                }
                each(k, x);
                k += 1;
            }
        }
    }
}

/// Heights of the wall's rows, the top (the wall surface) first.
pub fn row_heights(wall: &WallSection) -> Vec<f64> {
    (0..wall.rows)
        .map(|row| wall.y - row as f64 * wall.spacing * ROW_GAP_FRACTION)
        .collect()
}

/// The corners of a plane wall's footprint (x, and z in 3D, at the top and
/// the bottom row): the box of a scene without `[domain]` takes them in, as
/// it takes in the particles of a particle wall. Empty for a particle wall.
pub fn plane_wall_corners<const D: usize>(wall: &WallSection) -> Vec<SVector<f64, D>> {
    if wall.shape != super::schema::WallShape::Plane {
        return Vec::new();
    }
    let zs: Vec<f64> = match (&wall.z, D) {
        (Some(z), 3) => vec![z[0], z[1]],
        _ => vec![0.0],
    };
    let mut out = Vec::new();
    for &y in &[wall.y, wall_bottom(wall)] {
        for &x in &[wall.x[0], wall.x[1]] {
            for &z in &zs {
                let mut p = SVector::<f64, D>::zeros();
                p[0] = x;
                p[1] = y;
                if D == 3 {
                    p[2] = z;
                }
                out.push(p);
            }
        }
    }
    out
}

/// The height of the wall's bottom row: a fluid particle below it is behind the wall.
pub fn wall_bottom(wall: &WallSection) -> f64 {
    wall.y - (wall.rows as f64 - 1.0) * wall.spacing * ROW_GAP_FRACTION
}

/// Where the wall is, for the behind-the-wall check: the run's own (a fluid
/// particle behind the wall stops it) and the analysis's (`analysis::checks`).
#[derive(Clone, Copy, Debug)]
pub struct WallFootprint {
    /// The bottom row's height.
    pub bottom: f64,
    pub x: [f64; 2],
    pub z: Option<[f64; 2]>,
}

impl WallFootprint {
    pub fn from_scene(w: &WallSection) -> Self {
        Self {
            bottom: wall_bottom(w),
            x: [w.x[0], w.x[1]],
            z: w.z.as_ref().map(|z| [z[0], z[1]]),
        }
    }

    /// Is a point behind (below the bottom row and over the footprint of)
    /// the wall? Past the wall's end a particle may fall freely.
    pub fn behind<const D: usize>(&self, x: &SVector<f64, D>) -> bool {
        let over_x = x[0] >= self.x[0] && x[0] <= self.x[1];
        let over_z = match (self.z, D) {
            (Some(z), 3) => x[2] >= z[0] && x[2] <= z[1],
            _ => true,
        };
        x[1] < self.bottom && over_x && over_z
    }
}

/// The wall's barrier: the summed core potential a single particle must climb
/// to cross the wall, along the weakest normal path. For every lateral offset
/// in one wall cell the maximum of the summed potential along the normal is
/// found; the barrier is the smallest of those maxima.
pub fn wall_barrier(dimension: usize, wall: &WallSection) -> f64 {
    let core = HooverCore {
        strength: wall.strength,
        range: wall.range,
    };
    let s = wall.spacing;
    // An infinite wall patch: enough columns around the origin to cover the core range.
    let reach = (wall.range / s).ceil() as i64 + 2;
    let mut patch: Vec<[f64; 3]> = Vec::new();
    for row in 0..wall.rows {
        let shift = if row % 2 == 1 { 0.5 * s } else { 0.0 };
        let z_reach = if dimension == 3 { reach } else { 0 };
        for kz in -z_reach..=z_reach {
            for kx in -reach..=reach {
                let z = if dimension == 3 { kz as f64 * s + shift } else { 0.0 };
                patch.push([kx as f64 * s + shift, -(row as f64) * s * ROW_GAP_FRACTION, z]);
            }
        }
    }
    let samples = 16;
    let y_top = wall.range;
    let y_bottom = -(wall.rows as f64 - 1.0) * s * ROW_GAP_FRACTION - wall.range;
    let y_steps = ((y_top - y_bottom) / 0.005).ceil() as usize;
    let z_samples = if dimension == 3 { samples } else { 1 };
    let mut barrier = f64::INFINITY;
    for iz in 0..z_samples {
        for ix in 0..samples {
            let px = s * ix as f64 / samples as f64;
            let pz = if dimension == 3 {
                s * iz as f64 / samples as f64
            } else {
                0.0
            };
            let mut peak: f64 = 0.0;
            for iy in 0..=y_steps {
                let py = y_bottom + (y_top - y_bottom) * iy as f64 / y_steps as f64;
                let v: f64 = patch
                    .iter()
                    .map(|w| {
                        let r2 = (px - w[0]).powi(2) + (py - w[1]).powi(2) + (pz - w[2]).powi(2);
                        core.potential(r2)
                    })
                    .sum();
                peak = peak.max(v);
            }
            barrier = barrier.min(peak);
        }
    }
    barrier
}
