//! Neighbours within a radius: exactly (cell lists, for the run's own
//! particles and for the wall) and estimated from cell counts (for the fluid
//! of the scaled drops: 100M particles with about a thousand neighbours each
//! are 1e11 distance tests, the estimate is a few hundred million additions).

use std::collections::HashMap;

type Visit<'a> = &'a mut dyn FnMut([f64; 3]);

/// Integer cell of a position on a grid anchored at 0.
fn cell_of(p: [f64; 3], inv_cell: f64) -> [i64; 3] {
    p.map(|v| (v * inv_cell).floor() as i64)
}

/// Exact counts: the points sorted by cell, a cell as wide as the radius.
pub struct PointCells {
    inv_cell: f64,
    radius: f64,
    points: Vec<[f64; 3]>,
    runs: HashMap<[i64; 3], (usize, usize)>,
}

impl PointCells {
    pub fn new(mut points: Vec<[f64; 3]>, radius: f64) -> Self {
        let inv_cell = 1.0 / radius;
        points.sort_by_key(|&p| cell_of(p, inv_cell));
        let mut runs = HashMap::new();
        let mut start = 0;
        for k in 1..=points.len() {
            if k == points.len() || cell_of(points[k], inv_cell) != cell_of(points[start], inv_cell) {
                runs.insert(cell_of(points[start], inv_cell), (start, k));
                start = k;
            }
        }
        Self {
            inv_cell,
            radius,
            points,
            runs,
        }
    }

    /// Points at distance r < radius from `p` (p itself when it is one of
    /// them): the test the neighbour build makes (`r^2 < cutoff^2`).
    pub fn count_within(&self, p: [f64; 3]) -> usize {
        self.count_within_where(p, |_| true)
    }

    /// `count_within`, of the points `keep` accepts.
    pub fn count_within_where(&self, p: [f64; 3], keep: impl Fn(&[f64; 3]) -> bool) -> usize {
        let c = cell_of(p, self.inv_cell);
        let r2 = self.radius * self.radius;
        let mut n = 0;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(&(a, b)) = self.runs.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) else {
                        continue;
                    };
                    n += self.points[a..b]
                        .iter()
                        .filter(|q| (0..3).map(|d| (q[d] - p[d]).powi(2)).sum::<f64>() < r2 && keep(q))
                        .count();
                }
            }
        }
        n
    }
}

/// A column of cells along z: the running count, so that any run of
/// cells is summed with one subtraction.
struct Column {
    z0: i64,
    /// prefix[k]: the points in cells z0 .. z0 + k.
    prefix: Vec<u32>,
}

impl Column {
    /// Points in cells lo..=hi (clipped to the column).
    fn sum(&self, lo: i64, hi: i64) -> u32 {
        let n = self.prefix.len() as i64 - 1;
        let a = (lo - self.z0).clamp(0, n);
        let b = (hi + 1 - self.z0).clamp(0, n);
        if b <= a {
            0
        } else {
            self.prefix[b as usize] - self.prefix[a as usize]
        }
    }
}

/// Estimated counts within a radius: points are counted per cell (k cells
/// per radius), and a point's neighbours are the points of the cells whose
/// centres lie within the radius of its cell's centre, times the sphere's
/// volume over those cells' volume (so that a uniform bulk comes out
/// right). Near a surface the error is of the order of a cell's share of
/// the sphere; `tests` and the model's validation compare it with exact
/// counts.
pub struct CountGrid {
    inv_cell: f64,
    /// The stencil as runs along z: offsets (dx, dy, -a..=a) in cells.
    rows: Vec<(i64, i64, i64)>,
    scale: f64,
    /// Columns keyed by (x cell, y cell), cells along z.
    columns: HashMap<(i64, i64), Column>,
}

impl CountGrid {
    /// `points` visits every point; it is called twice (the column ranges,
    /// then the counts), so the points need not be stored.
    pub fn new(radius: f64, cells_per_radius: i64, points: &dyn Fn(Visit)) -> Self {
        let k = cells_per_radius.max(1);
        let inv_cell = k as f64 / radius;
        let mut rows = Vec::new();
        for dx in -k..=k {
            for dy in -k..=k {
                let left = k * k - dx * dx - dy * dy;
                if left >= 0 {
                    rows.push((dx, dy, (left as f64).sqrt().floor() as i64));
                }
            }
        }
        let cells: i64 = rows.iter().map(|r| 2 * r.2 + 1).sum();
        let scale = 4.0 / 3.0 * std::f64::consts::PI * (k * k * k) as f64 / cells as f64;
        let mut ranges: HashMap<(i64, i64), (i64, i64)> = HashMap::new();
        points(&mut |p| {
            let c = cell_of(p, inv_cell);
            let r = ranges.entry((c[0], c[1])).or_insert((c[2], c[2]));
            r.0 = r.0.min(c[2]);
            r.1 = r.1.max(c[2]);
        });
        let mut columns: HashMap<(i64, i64), Column> = ranges
            .into_iter()
            .map(|(key, (lo, hi))| {
                let column = Column {
                    z0: lo,
                    prefix: vec![0; (hi - lo + 2) as usize],
                };
                (key, column)
            })
            .collect();
        points(&mut |p| {
            let c = cell_of(p, inv_cell);
            let column = columns.get_mut(&(c[0], c[1])).expect("every point's column was made");
            column.prefix[(c[2] - column.z0 + 1) as usize] += 1;
        });
        for column in columns.values_mut() {
            for k in 1..column.prefix.len() {
                column.prefix[k] += column.prefix[k - 1];
            }
        }
        Self {
            inv_cell,
            rows,
            scale,
            columns,
        }
    }

    /// The stencil sum of cell c (points, unscaled).
    fn stencil_sum(&self, c: [i64; 3]) -> u32 {
        let mut n = 0;
        for &(dx, dy, a) in &self.rows {
            if let Some(column) = self.columns.get(&(c[0] + dx, c[1] + dy)) {
                n += column.sum(c[2] - a, c[2] + a);
            }
        }
        n
    }

    /// Estimated points within the radius of `p` (any position).
    pub fn estimate(&self, p: [f64; 3]) -> f64 {
        self.scale * self.stencil_sum(cell_of(p, self.inv_cell)) as f64
    }

    /// The estimates of the occupied cells and of the cells next to them,
    /// looked up by position (`CellEstimates::at`): a few hash lookups per
    /// point instead of one per stencil row.
    pub fn occupied_estimates(&self) -> CellEstimates {
        // Every column next to an occupied one, over its neighbours' z
        // ranges widened by a cell: the cells an interpolation may read.
        let mut ranges: HashMap<(i64, i64), (i64, i64)> = HashMap::new();
        for (&(cx, cy), column) in &self.columns {
            let (lo, hi) = (column.z0 - 1, column.z0 + column.prefix.len() as i64 - 1);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    let r = ranges.entry((cx + dx, cy + dy)).or_insert((lo, hi));
                    r.0 = r.0.min(lo);
                    r.1 = r.1.max(hi);
                }
            }
        }
        let columns = ranges
            .into_iter()
            .map(|((cx, cy), (lo, hi))| {
                let mut sums = vec![0u32; (hi - lo + 1) as usize];
                for &(dx, dy, a) in &self.rows {
                    let Some(other) = self.columns.get(&(cx + dx, cy + dy)) else {
                        continue;
                    };
                    for (k, s) in sums.iter_mut().enumerate() {
                        let z = lo + k as i64;
                        *s += other.sum(z - a, z + a);
                    }
                }
                let estimates = sums.iter().map(|&s| (self.scale * s as f64) as f32).collect();
                ((cx, cy), (lo, estimates))
            })
            .collect();
        CellEstimates {
            inv_cell: self.inv_cell,
            columns,
        }
    }
}

/// `CountGrid::estimate` at the centres of the occupied cells and their
/// neighbours, interpolated (trilinear) to a point's position: a point
/// near a free surface has fewer neighbours than the centre of its cell,
/// and the interpolation follows the fall across the cell.
pub struct CellEstimates {
    inv_cell: f64,
    columns: HashMap<(i64, i64), (i64, Vec<f32>)>,
}

impl CellEstimates {
    fn cell(&self, cx: i64, cy: i64, cz: i64) -> f64 {
        self.columns
            .get(&(cx, cy))
            .and_then(|(z0, e)| usize::try_from(cz - z0).ok().and_then(|k| e.get(k)))
            .map_or(0.0, |&e| f64::from(e))
    }

    /// The estimate at `p` (0 far from every point).
    pub fn at(&self, p: [f64; 3]) -> f64 {
        // Cell-centre coordinates: cell c's centre is at c + 1/2.
        let u = p.map(|v| v * self.inv_cell - 0.5);
        let c = u.map(|v| v.floor() as i64);
        let f: [f64; 3] = std::array::from_fn(|d| u[d] - c[d] as f64);
        let mut e = 0.0;
        for (i, wx) in [(0, 1.0 - f[0]), (1, f[0])] {
            for (j, wy) in [(0, 1.0 - f[1]), (1, f[1])] {
                let Some((z0, est)) = self.columns.get(&(c[0] + i, c[1] + j)) else {
                    continue;
                };
                let at = |z: i64| {
                    usize::try_from(z - z0)
                        .ok()
                        .and_then(|k| est.get(k))
                        .map_or(0.0, |&v| f64::from(v))
                };
                e += wx * wy * ((1.0 - f[2]) * at(c[2]) + f[2] * at(c[2] + 1));
            }
        }
        e
    }

    /// The estimate at the centre of `p`'s cell (no interpolation).
    pub fn at_cell_centre(&self, p: [f64; 3]) -> f64 {
        let c = cell_of(p, self.inv_cell);
        self.cell(c[0], c[1], c[2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(n: i64, spacing: f64) -> Vec<[f64; 3]> {
        let mut points = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    points.push([i as f64, j as f64, k as f64].map(|v| (v + 0.5) * spacing));
                }
            }
        }
        points
    }

    #[test]
    fn exact_counts_are_the_lattice_points_in_the_ball() {
        // Unit lattice, radius 1.5: the centre and its 6 + 12 neighbours at
        // distance 1 and sqrt 2 (sqrt 3 > 1.5 is out); a corner has 1 + 3 + 3.
        let points = cube(5, 1.0);
        let cells = PointCells::new(points, 1.5);
        assert_eq!(cells.count_within([2.5, 2.5, 2.5]), 19);
        assert_eq!(cells.count_within([0.5, 0.5, 0.5]), 7);
        // Strictly inside: radius 1 on the unit lattice holds the point alone.
        let unit = PointCells::new(cube(3, 1.0), 1.0);
        assert_eq!(unit.count_within([1.5, 1.5, 1.5]), 1);
        // Negative coordinates are cells too.
        let shifted = PointCells::new(cube(5, 1.0).iter().map(|p| p.map(|v| v - 2.5)).collect(), 1.5);
        assert_eq!(shifted.count_within([0.0, 0.0, 0.0]), 19);
    }

    #[test]
    fn the_estimate_is_right_in_the_bulk_and_near_a_face() {
        // A 40^3 block at spacing 0.83, radius 5.4 (the 3D impact's list
        // radius): a bulk point has about 4/3 pi 5.4^3 / 0.83^3 = 1153.5
        // neighbours.
        let points = cube(40, 0.83);
        let visit = |f: Visit| points.iter().for_each(|&p| f(p));
        let grid = CountGrid::new(5.4, 3, &visit);
        let exact = PointCells::new(points.clone(), 5.4);
        let centre = points[20 * 1600 + 20 * 40 + 20];
        let bulk = exact.count_within(centre) as f64;
        assert!((bulk - 1153.5).abs() < 60.0, "{bulk}");
        let estimates = grid.occupied_estimates();
        let guess = estimates.at(centre);
        assert!((guess / bulk - 1.0).abs() < 0.03, "{guess} against {bulk}");
        assert_eq!(grid.estimate(centre) as f32 as f64, estimates.at_cell_centre(centre));
        // On the face of the block about half the ball is inside; the
        // estimate follows within 10 %. The mean over a row of points from
        // the face inwards follows within 3 %.
        let face = points[20 * 1600 + 20 * 40];
        let (e, x) = (estimates.at(face), exact.count_within(face) as f64);
        eprintln!("face {e} {x} centre {}", estimates.at_cell_centre(face));
        eprintln!("bulk {guess} {bulk}");
        assert!((e / x - 1.0).abs() < 0.10, "{e} against {x}");
        let row: Vec<[f64; 3]> = (0..12).map(|k| points[20 * 1600 + 20 * 40 + k]).collect();
        let e: f64 = row.iter().map(|&p| estimates.at(p)).sum();
        let x: f64 = row.iter().map(|&p| exact.count_within(p) as f64).sum();
        eprintln!("row {e} {x}");
        assert!((e / x - 1.0).abs() < 0.03, "{e} against {x}");
        // Far from every point: nothing, and no cell.
        assert_eq!(grid.estimate([-100.0, 0.0, 0.0]), 0.0);
        assert_eq!(estimates.at([-100.0, 0.0, 0.0]), 0.0);
    }
}
