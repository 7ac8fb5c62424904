//! Long-range van der Waals attraction with kernel H = 2h (docs/model.md §4, §10).
//!
//! Because p_L / rhoL^2 = -a for every particle, the attractive force is the
//! pair-potential form +2a sum_j m_j grad_i W_ij(H): it needs positions only,
//! so the long pass needs no density and no exchange of pass-1 fields.
//!   dv_i/dt += 2a m_j grad_i W_ij(H)
//!   du_i/dt += -a m_j v_ij . grad_i W_ij(H)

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

    /// (acceleration per unit m_j, du/dt per unit m_j) of one pair (tests,
    /// and the definition the sums above factor).
    #[inline]
    pub fn pair<const D: usize>(
        &self,
        v_ij: &SVector<f64, D>,
        grad_w_long: &SVector<f64, D>,
    ) -> (SVector<f64, D>, f64) {
        (grad_w_long * (2.0 * self.a), -self.a * v_ij.dot(grad_w_long))
    }
}
