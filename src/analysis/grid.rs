//! A fixed-radius neighbour search for the analysis: points hashed into
//! cubic cells of the search radius, so a query visits 3^D cells. (The
//! solver's cell lists in `neighbors.rs` serve the step's particle storage
//! and canonical order; the analysis needs neither.)

use nalgebra::SVector;
use std::collections::HashMap;

pub struct Grid<'a, const D: usize> {
    points: &'a [SVector<f64, D>],
    cell: f64,
    cells: HashMap<[i64; D], Vec<u32>>,
}

impl<'a, const D: usize> Grid<'a, D> {
    /// A grid over `points` for searches up to `radius` (> 0).
    pub fn new(points: &'a [SVector<f64, D>], radius: f64) -> Self {
        let mut cells: HashMap<[i64; D], Vec<u32>> = HashMap::new();
        for (i, x) in points.iter().enumerate() {
            cells.entry(Self::key(x, radius)).or_default().push(i as u32);
        }
        Self {
            points,
            cell: radius,
            cells,
        }
    }

    fn key(x: &SVector<f64, D>, cell: f64) -> [i64; D] {
        std::array::from_fn(|k| (x[k] / cell).floor() as i64)
    }

    /// Call `visit(j, r^2)` for every point j != i closer to point i than
    /// `radius` (at most the grid's radius).
    pub fn for_each_within(&self, i: usize, radius: f64, mut visit: impl FnMut(usize, f64)) {
        debug_assert!(radius <= self.cell * (1.0 + 1e-12));
        let x = &self.points[i];
        let centre = Self::key(x, self.cell);
        let r2 = radius * radius;
        for offset in 0..3usize.pow(D as u32) {
            let mut key = centre;
            let mut rest = offset;
            for k in key.iter_mut() {
                *k += (rest % 3) as i64 - 1;
                rest /= 3;
            }
            let Some(members) = self.cells.get(&key) else { continue };
            for &j in members {
                let j = j as usize;
                if j == i {
                    continue;
                }
                let d2 = (self.points[j] - x).norm_squared();
                if d2 < r2 {
                    visit(j, d2);
                }
            }
        }
    }

    /// How many points are closer to point i than `radius`.
    pub fn count_within(&self, i: usize, radius: f64) -> usize {
        let mut n = 0;
        self.for_each_within(i, radius, |_, _| n += 1);
        n
    }
}
