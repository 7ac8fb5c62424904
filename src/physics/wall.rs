//! The wall (scene section `[wall]`): a Hoover core that repels (paper §4:
//! c_r = 1.5, sigma = 1) and, with `wall.a_w`, an attraction that wets
//! (docs/model.md, the wetting wall):
//!   dv_i/dt += 2 a_w sum_w m_w grad_i W(r_iw, H),
//! the fluid-fluid attraction's pair form (`attraction.rs`) with a_w for a.
//! The wall is fixed, so the attraction is conservative with the potential
//! energy -2 a_w m_i m_w W(r_iw, H) per pair, counted in the energy budget
//! (`diagnostics.rs`). Wall particles add no density.
//!
//! Two shapes of the same wall: `particles`, the staggered rows of fixed
//! particles (`scene/wall.rs`), and `plane`, the same rows smeared into
//! uniform sheets (`plane_wall.rs`), whose force depends on the distance to
//! the wall only.

use super::core::HooverCore;
use super::plane_wall::PlaneWall;
use crate::kernel::Kernel;
use nalgebra::SVector;

#[derive(Clone, Debug)]
pub struct Wall<const D: usize> {
    pub core: HooverCore,
    /// The wall attraction; None when the wall only repels.
    pub adhesion: Option<Adhesion<D>>,
    /// The sheets of a plane wall; None for a wall of particles.
    pub plane: Option<PlaneWall>,
}

/// The wall attraction a_w with its kernel (support H, the attraction's).
#[derive(Clone, Copy, Debug)]
pub struct Adhesion<const D: usize> {
    pub a_w: f64,
    pub kernel: Kernel<D>,
}

impl<const D: usize> Wall<D> {
    pub const NAME: &'static str = "wall";

    /// Radius within which a wall particle acts on a fluid particle: the
    /// core's range, or H when the wall attracts. None for a plane wall,
    /// which has no particles to list.
    pub fn particle_cutoff(&self) -> Option<f64> {
        if self.plane.is_some() {
            return None;
        }
        Some(match &self.adhesion {
            Some(a) => self.core.range.max(a.kernel.h),
            None => self.core.range,
        })
    }
}

impl<const D: usize> Adhesion<D> {
    /// One wall particle's term of sum_w m_w grad_i W(r_iw, H) (zero beyond H);
    /// the force pass sums the terms and scales once by `scale`.
    #[inline]
    pub fn gradient_term(&self, m_w: f64, x_iw: &SVector<f64, D>, r2: f64) -> SVector<f64, D> {
        let h = self.kernel.h;
        if r2 >= h * h {
            return SVector::zeros();
        }
        x_iw * (m_w * self.kernel.dwdr_over_r_inside(r2.sqrt()))
    }

    /// The factor 2 a_w of the summed gradient terms.
    #[inline]
    pub fn scale(&self) -> f64 {
        2.0 * self.a_w
    }

    /// Potential energy of a fluid particle of mass m_i and a wall particle
    /// of mass m_w at distance^2 r2: -2 a_w m_i m_w W(r, H).
    #[inline]
    pub fn potential(&self, m_i: f64, m_w: f64, r2: f64) -> f64 {
        let h = self.kernel.h;
        if r2 >= h * h {
            return 0.0;
        }
        -2.0 * self.a_w * m_i * m_w * self.kernel.w_inside(r2.sqrt())
    }
}
