//! The run's particles scaled up: every fluid particle becomes an m x m x m
//! block of particles at the run's spacing and the positions scale by m, so
//! the drop keeps its shape and its density at m^3 times the particles. The
//! wall stays a wall: each wall particle becomes an m x m patch at the
//! wall's spacing in its plane (x, z), at the same height, so the scaled
//! drop lies on a wall m times wider with the same rows.
//!
//! The children are never stored: they are made again, in the same order,
//! whenever a pass visits them (100M positions would be 2.4 GB).

/// The particles of the snapshot the model scales up.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Parents {
    pub fluid: Vec<[f64; 3]>,
    /// Wall particles (their plane is x-z, at fixed y).
    pub wall: Vec<[f64; 3]>,
}

/// How a parent becomes its children.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scaling {
    /// m: children per parent along each axis.
    pub factor: usize,
    /// Spacing of a fluid parent's block (the run's particle spacing).
    pub spacing: f64,
    /// Spacing of a wall parent's patch (the wall's own lattice spacing).
    pub wall_spacing: f64,
    /// Fluid positions scale about this point: x' = o + m (x - o). The wall
    /// scales about it in x and z only.
    pub origin: [f64; 3],
}

impl Scaling {
    /// The scaling that keeps the drop's lowest layer at its height: the
    /// origin's height is half a spacing below the lowest fluid particle,
    /// so the lowest child of the lowest parent lands where that parent
    /// was (a block's lowest child sits (m - 1) s / 2 below its centre).
    /// In x and z the origin is the fluid's centroid.
    pub fn about_the_drop(parents: &Parents, factor: usize, spacing: f64, wall_spacing: f64) -> Self {
        let n = parents.fluid.len().max(1) as f64;
        let mean = |d: usize| parents.fluid.iter().map(|p| p[d]).sum::<f64>() / n;
        let lowest = parents.fluid.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
        let lowest = if lowest.is_finite() { lowest } else { 0.0 };
        Self {
            factor,
            spacing,
            wall_spacing,
            origin: [mean(0), lowest - 0.5 * spacing, mean(2)],
        }
    }

    /// Offsets of a block's children along one axis: (k - (m - 1)/2) s.
    fn offsets(&self, spacing: f64) -> impl Iterator<Item = f64> + Clone {
        let m = self.factor;
        let half = (m as f64 - 1.0) / 2.0;
        (0..m).map(move |k| (k as f64 - half) * spacing)
    }

    /// The m^3 children of a fluid particle at `p`.
    pub fn fluid_children(&self, p: [f64; 3], mut visit: impl FnMut([f64; 3])) {
        let m = self.factor as f64;
        let c: [f64; 3] = std::array::from_fn(|d| self.origin[d] + m * (p[d] - self.origin[d]));
        let o = self.offsets(self.spacing);
        for dx in o.clone() {
            for dy in o.clone() {
                for dz in o.clone() {
                    visit([c[0] + dx, c[1] + dy, c[2] + dz]);
                }
            }
        }
    }

    /// The m^2 children of a wall particle at `p`: its height is kept.
    pub fn wall_children(&self, p: [f64; 3], mut visit: impl FnMut([f64; 3])) {
        let m = self.factor as f64;
        let cx = self.origin[0] + m * (p[0] - self.origin[0]);
        let cz = self.origin[2] + m * (p[2] - self.origin[2]);
        let o = self.offsets(self.wall_spacing);
        for dx in o.clone() {
            for dz in o.clone() {
                visit([cx + dx, p[1], cz + dz]);
            }
        }
    }

    pub fn fluid_count(&self, parents: &Parents) -> usize {
        parents.fluid.len() * self.factor.pow(3)
    }

    pub fn wall_count(&self, parents: &Parents) -> usize {
        parents.wall.len() * self.factor.pow(2)
    }

    /// Every fluid child, then every wall child, in a fixed order.
    pub fn for_each(&self, parents: &Parents, mut visit: impl FnMut([f64; 3], bool)) {
        for &p in &parents.fluid {
            self.fluid_children(p, |c| visit(c, true));
        }
        for &p in &parents.wall {
            self.wall_children(p, |c| visit(c, false));
        }
    }

    /// Every fluid child, in the order of `for_each`.
    pub fn for_each_fluid(&self, parents: &Parents, mut visit: impl FnMut([f64; 3])) {
        for &p in &parents.fluid {
            self.fluid_children(p, &mut visit);
        }
    }

    /// Every wall child, in the order of `for_each`.
    pub fn for_each_wall(&self, parents: &Parents, mut visit: impl FnMut([f64; 3])) {
        for &p in &parents.wall {
            self.wall_children(p, &mut visit);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lattice_scaled_up_is_the_same_lattice_larger() {
        // A 2 x 2 x 2 cube of spacing 1 scaled by 3 is a 6 x 6 x 6 cube of
        // spacing 1: every child on the lattice, none twice.
        let mut fluid = Vec::new();
        for i in 0..2 {
            for j in 0..2 {
                for k in 0..2 {
                    fluid.push([i as f64, 1.0 + j as f64, k as f64]);
                }
            }
        }
        let parents = Parents { fluid, wall: vec![] };
        let s = Scaling::about_the_drop(&parents, 3, 1.0, 0.5);
        assert_eq!(s.origin, [0.5, 0.5, 0.5]);
        let mut seen = std::collections::BTreeSet::new();
        s.for_each_fluid(&parents, |c| {
            // On the integer lattice (parent 0 -> block centre -1, parent 1 -> 2).
            let key = c.map(|v| {
                assert!((v - v.round()).abs() < 1e-12, "{c:?}");
                v.round() as i64
            });
            assert!(seen.insert(key), "{c:?} twice");
        });
        assert_eq!(seen.len(), 216);
        assert_eq!(s.fluid_count(&parents), 216);
        for d in 0..3 {
            let lo = seen.iter().map(|k| k[d]).min().unwrap();
            let hi = seen.iter().map(|k| k[d]).max().unwrap();
            // x and z: -2..=3 about the centroid 0.5; y: the lowest layer
            // stays at the parents' lowest height 1.
            assert_eq!((lo, hi), if d == 1 { (1, 6) } else { (-2, 3) }, "axis {d}");
        }
    }

    #[test]
    fn wall_patches_keep_the_height_and_tile_the_plane() {
        let parents = Parents {
            fluid: vec![[0.0, 1.0, 0.0]],
            wall: vec![[0.0, -0.5, 0.0], [0.5, -0.5, 0.0], [1.0, 0.0, 0.5]],
        };
        let s = Scaling::about_the_drop(&parents, 4, 1.0, 0.5);
        let mut walls = Vec::new();
        s.for_each_wall(&parents, |c| walls.push(c));
        assert_eq!(walls.len(), 3 * 16);
        assert_eq!(s.wall_count(&parents), 48);
        assert!(walls[..32].iter().all(|c| c[1] == -0.5));
        assert!(walls[32..].iter().all(|c| c[1] == 0.0));
        // Two neighbouring wall parents: patches of spacing 0.5 side by side,
        // x from -0.75 to 2.75 without a gap or an overlap.
        let mut xs: Vec<f64> = walls[..32].iter().filter(|c| c[2] == -0.75).map(|c| c[0]).collect();
        xs.sort_by(f64::total_cmp);
        let expected: Vec<f64> = (0..8).map(|k| -0.75 + 0.5 * k as f64).collect();
        assert_eq!(xs, expected);
        let mut all = 0;
        s.for_each(&parents, |_, _| all += 1);
        assert_eq!(all, 64 + 48);
    }
}
