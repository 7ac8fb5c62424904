//! The initial-state checks: the drops against the wall and the domain box
//! (before the relaxation on the lattice, and after it exactly), and the
//! wall's barrier against the impact's kinetic energy.

use super::bounds::Bounds;
use super::contact_speed::contact_speed_limit;
use super::part::Part;
use crate::domain::Domain;
use crate::particles::Particles;
use crate::physics::Physics;
use crate::scene::schema::{BarrierCheck, Scene, WallShape};
use crate::scene::wall::wall_barrier;
use crate::scene::SceneError;
use nalgebra::SVector;
use std::collections::HashMap;

/// Before any relaxation: refuse drops whose (scaled, placed) lattice lies
/// deeper than `margin` inside the wall or farther than `margin` outside the
/// domain box. Relaxation moves a drop's surface by less than the margin
/// (two lattice spacings are used), so a drop refused here would be refused
/// after it, minutes later for a large drop; closer cases are left to the
/// exact checks on the relaxed drops.
pub fn check_lattice<const D: usize>(
    scene: &Scene,
    drops: &[Part<D>],
    margin: f64,
    domain: &Domain,
) -> Result<(), SceneError> {
    if let Some(w) = &scene.wall {
        for (k, points) in drops.iter().enumerate() {
            if let Some((_, x)) = points.first_failure(domain, |x| x[1] >= w.y - margin) {
                return Err(SceneError::new(
                    &format!("drop.{k}.center"),
                    &format!(
                        "drop {k} overlaps the wall: its lattice (before relaxation) has a particle at y = {:.3}, below the wall surface y = {}",
                        x[1], w.y
                    ),
                    &format!("a placement whose lowest particle is at least wall.range = {} above wall.y (e.g. place = \"on_wall\")", w.range),
                ));
            }
        }
    }
    if let Some(b) = &scene.domain {
        let bounds = Bounds::<D>::new(
            SVector::from_iterator(b.min.iter().map(|v| v - margin)),
            SVector::from_iterator(b.max.iter().map(|v| v + margin)),
        );
        for (k, points) in drops.iter().enumerate() {
            if points.first_failure(domain, |x| !bounds.outside(x)).is_some() {
                return Err(outside_box(&format!(
                    "drop {k}'s lattice (before relaxation) reaches outside the domain box"
                )));
            }
        }
    }
    Ok(())
}

fn outside_box(what: &str) -> SceneError {
    SceneError::new(
        "domain",
        what,
        "a domain.min/domain.max that contains every initial particle (or leave [domain] out)",
    )
}

/// Every initial particle (drops, then wall: `k` is the particle's id) must
/// lie inside the domain box.
pub fn check_inside_box<const D: usize>(
    bounds: &Bounds<D>,
    particles: &Particles<D>,
    domain: &Domain,
) -> Result<(), SceneError> {
    // The lowest id outside, over every rank's part (ids below 2^53: exact as f64).
    let local = (0..particles.len())
        .filter(|&i| bounds.outside(&particles.position[i]))
        .map(|i| particles.id[i] as f64)
        .fold(f64::INFINITY, f64::min);
    match domain.global_min(local) {
        k if k.is_finite() => Err(outside_box(&format!("particle {k} starts outside the domain box"))),
        _ => Ok(()),
    }
}

/// No drop particle below the wall surface or within the core range of a
/// wall particle.
pub fn check_wall_overlap<const D: usize>(
    scene: &Scene,
    drops: &[Part<D>],
    wall: &[SVector<f64, D>],
    domain: &Domain,
) -> Result<(), SceneError> {
    let Some(w) = &scene.wall else { return Ok(()) };
    let near_wall = PointCells::new(wall, w.range);
    for (k, points) in drops.iter().enumerate() {
        let clear = |x: &SVector<f64, D>| {
            // A plane wall's top sheet acts like a row of wall particles at every x.
            let below = match w.shape {
                WallShape::Particles => x[1] < w.y + 1e-12,
                WallShape::Plane => x[1] < w.y + w.range - 1e-12,
            };
            !(below || near_wall.any_within(x, w.range))
        };
        if let Some((_, x)) = points.first_failure(domain, clear) {
            return Err(SceneError::new(
                &format!("drop.{k}.center"),
                &format!(
                    "drop {k} overlaps the wall: a particle at y = {:.3} is within the core range {} of the wall surface y = {}",
                    x[1], w.range, w.y
                ),
                &format!("a placement whose lowest particle is at least wall.range = {} above wall.y (e.g. place = \"on_wall\")", w.range),
            ));
        }
    }
    Ok(())
}

/// Points binned in cells of a given size, to ask whether any lies within
/// that distance of a position: the 3^D cells around it are enough, so the
/// wall-overlap check is O(N_fluid + N_wall), not their product (a 1M drop
/// on its wall would be 10^12 distance tests).
struct PointCells<'a, const D: usize> {
    points: &'a [SVector<f64, D>],
    inv_cell: f64,
    cells: HashMap<[i64; D], Vec<u32>>,
}

impl<'a, const D: usize> PointCells<'a, D> {
    fn new(points: &'a [SVector<f64, D>], cell: f64) -> Self {
        let inv_cell = 1.0 / cell;
        let mut cells: HashMap<[i64; D], Vec<u32>> = HashMap::new();
        for (k, x) in points.iter().enumerate() {
            cells.entry(Self::cell_of(x, inv_cell)).or_default().push(k as u32);
        }
        Self {
            points,
            inv_cell,
            cells,
        }
    }

    fn cell_of(x: &SVector<f64, D>, inv_cell: f64) -> [i64; D] {
        std::array::from_fn(|d| (x[d] * inv_cell).floor() as i64)
    }

    /// Is any point at distance < `radius` (at most the cell size) from x?
    fn any_within(&self, x: &SVector<f64, D>, radius: f64) -> bool {
        let centre = Self::cell_of(x, self.inv_cell);
        (0..3usize.pow(D as u32)).any(|s| {
            let mut rest = s;
            let cell: [i64; D] = std::array::from_fn(|d| {
                let off = (rest % 3) as i64 - 1;
                rest /= 3;
                centre[d] + off
            });
            self.cells
                .get(&cell)
                .is_some_and(|ks| ks.iter().any(|&k| (self.points[k as usize] - x).norm() < radius))
        })
    }
}

/// docs/model.md §24 item 2: compare the wall's barrier with the largest kinetic
/// energy per particle the scene can produce (initial speed plus the fall).
pub fn check_barrier<const D: usize>(
    scene: &Scene,
    physics: &Physics<D>,
    drops: &[Part<D>],
    domain: &Domain,
) -> Result<(), SceneError> {
    let Some(w) = &scene.wall else { return Ok(()) };
    let barrier = match physics.wall.as_ref().and_then(|w| w.plane.as_ref()) {
        Some(plane) => plane.barrier(),
        None => wall_barrier(D, w),
    };
    let g = physics.gravity.map(|g| g.normal()).unwrap_or(0.0);
    let mut energy: f64 = 0.0;
    for (drop, points) in scene.drops.iter().zip(drops) {
        let v2: f64 = drop
            .velocity
            .as_ref()
            .map(|v| v.iter().map(|x| x * x).sum())
            .unwrap_or(0.0);
        // The fall of the drop's centre of mass to the wall surface.
        let height = (points.centroid(domain)[1] - w.y).max(0.0);
        energy = energy.max(scene.material.mass * (0.5 * v2 + g * height));
    }
    let message = format!(
        "the wall's barrier {barrier:.3} (summed core potential on the weakest path) is below the largest kinetic energy per particle {energy:.3}: the drop would pass through the wall"
    );
    let allowed = "a barrier above that energy: raise wall.strength (the barrier scales as strength/spacing), lower wall.spacing, or lower the speed; or wall.barrier_check = \"warn\" to run anyway";
    if barrier < energy {
        match w.barrier_check {
            BarrierCheck::Refuse => return Err(SceneError::new("wall.strength", &message, allowed)),
            BarrierCheck::Warn => {
                log::warn!("{message}; running anyway (wall.barrier_check = \"warn\"); a leak stops the run")
            }
        }
    } else if barrier < 3.0 * energy {
        log::warn!("wall barrier {barrier:.3} is less than 3x the largest kinetic energy per particle {energy:.3}: the whole drop pushes its bottom layer, the wall may leak");
    } else {
        log::info!("wall barrier {barrier:.3} against the largest kinetic energy per particle {energy:.3}");
    }
    // After the refusal, so that a refused scene prints its one error line only.
    for (k, (drop, points)) in scene.drops.iter().zip(drops).enumerate() {
        let v2: f64 = drop
            .velocity
            .as_ref()
            .map(|v| v.iter().map(|x| x * x).sum())
            .unwrap_or(0.0);
        // The speed at first contact: the fall of the drop's bottom to the wall.
        let Bounds { min: lo, max: hi } = points.bounds(domain);
        let speed = (v2 + 2.0 * g * (lo[1] - w.y).max(0.0)).sqrt();
        // The table's D is the disk's diameter; a block's is its width.
        let diameter = drop.diameter.unwrap_or(hi[0] - lo[0] + drop.spacing);
        let limit = contact_speed_limit(diameter);
        // 2 % above: the fall from the placement gap adds a little to a
        // drop launched at exactly a measured speed.
        if speed > 1.02 * limit {
            log::warn!(
                "drop {k} meets the wall at speed {speed:.3} (reduced), above {limit:.3}, the fastest impact of a drop this size (D {diameter:.1}) that passed first contact in docs/stability.md: expect the run to stop there on the density"
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cell grid answers what testing every point answers, near and
    /// across cell faces, for negative coordinates too.
    fn any_within_matches_every_point<const D: usize>() {
        let mut uniform = crate::test_support::uniform(0x2545_f491_4f6c_dd1du64);
        let points: Vec<SVector<f64, D>> = (0..400).map(|_| SVector::from_fn(|_, _| uniform(-6.0, 6.0))).collect();
        let radius = 0.7;
        let cells = PointCells::new(&points, radius);
        let (mut near, mut far) = (0, 0);
        for _ in 0..4000 {
            let x = SVector::<f64, D>::from_fn(|_, _| uniform(-7.0, 7.0));
            let expected = points.iter().any(|p| (p - x).norm() < radius);
            assert_eq!(cells.any_within(&x, radius), expected, "{x:?}");
            if expected {
                near += 1;
            } else {
                far += 1;
            }
        }
        assert!(
            near > 100 && far > 100,
            "{near} near, {far} far: the sample tests both answers"
        );
    }

    #[test]
    fn point_cells_agree_with_the_brute_force_test() {
        any_within_matches_every_point::<2>();
        any_within_matches_every_point::<3>();
    }
}
