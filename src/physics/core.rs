//! The Hoover core potential (paper eqs. 17-18, docs/model.md §8), shared by the
//! wall (`wall.rs`) and the fluid-fluid anti-clumping core (`anti_clumping.rs`):
//!   phi_c(r) = (c_r/4)(1 - r^2/s^2)^4 for r < s
//!   F_c = c_r (2r/s^2)(1 - r^2/s^2)^3 along x_i - x_other

use nalgebra::SVector;

/// Strength c_r and range s of one core potential.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HooverCore {
    pub strength: f64,
    pub range: f64,
}

impl HooverCore {
    /// Potential energy of a pair at distance^2 r2.
    #[inline]
    pub fn potential(&self, r2: f64) -> f64 {
        let s2 = self.range * self.range;
        if r2 >= s2 {
            return 0.0;
        }
        let t = 1.0 - r2 / s2;
        0.25 * self.strength * t * t * t * t
    }

    /// Force on i from the other particle, x_ij = x_i - x_other. Written as
    /// c_r (2/s^2)(1 - r^2/s^2)^3 x_ij, so it needs no division by r.
    #[inline]
    pub fn force<const D: usize>(&self, x_ij: &SVector<f64, D>, r2: f64) -> SVector<f64, D> {
        let s2 = self.range * self.range;
        if r2 >= s2 {
            return SVector::zeros();
        }
        let t = 1.0 - r2 / s2;
        x_ij * (self.strength * 2.0 / s2 * t * t * t)
    }
}
