//! Long-range van der Waals attraction with kernel H = 2h (docs/model.md §4, §10).
//!
//! Because p_L / rhoL^2 = -a for every particle, the attractive force is the
//! pair-potential form +2a sum_j m_j grad_i W_ij(H): it needs positions only,
//! so the long pass needs no density and no exchange of pass-1 fields.
//!   dv_i/dt += 2a m_j grad_i W_ij(H)
//!   du_i/dt += -a m_j v_ij . grad_i W_ij(H)

use crate::kernel::Kernel;
use nalgebra::SVector;

/// Scene section `[attraction]`.
#[derive(Clone, Copy, Debug)]
pub struct Attraction {
    /// The vdW attraction parameter a.
    pub a: f64,
}

impl Attraction {
    pub const NAME: &'static str = "attraction";

    /// (acceleration, du/dt) of particle i from the sums over its neighbours
    /// S = sum_j m_j grad_i W_ij(H) and w = sum_j m_j v_ij . grad_i W_ij(H):
    /// the force pass sums first and scales once.
    #[inline]
    pub fn sums<const D: usize>(&self, grad_sum: &SVector<f64, D>, work_sum: f64) -> (SVector<f64, D>, f64) {
        (grad_sum * (2.0 * self.a), -self.a * work_sum)
    }

    /// One pair's term of the first sum that `sums` scales, m_j grad_i W_ij(H),
    /// for a pair at distance r < H. The force pass adds it for every
    /// neighbour (short and long part of the row alike); the mass goes into
    /// the kernel factor first, so the sum is the one the scaling factors out.
    #[inline]
    pub fn gradient_term<const D: usize>(
        long: &Kernel<D>,
        m_j: f64,
        x_ij: &SVector<f64, D>,
        r: f64,
    ) -> SVector<f64, D> {
        x_ij * (m_j * long.dwdr_over_r_inside(r))
    }

    /// The same pair's term of the second sum (energy mode only):
    /// v_ij . m_j grad_i W_ij(H), from its `gradient_term`.
    #[inline]
    pub fn work_term<const D: usize>(v_ij: &SVector<f64, D>, gradient_term: &SVector<f64, D>) -> f64 {
        v_ij.dot(gradient_term)
    }
}
