//! Heat conduction (docs/model.md §12; the paper's eq. 8 has the sign wrong):
//!   Q_i = -kappa sum_j (m_j / rho_ij)(T_j - T_i) grad_i W_ij(h)   (= -kappa grad T)
//!   du_i/dt += - m_j (Q_i/rho_i^2 + Q_j/rho_j^2) . grad_i W_ij(h)
//! Needs its own pass (pass 2) and exchange of Q, so it is only built in
//! energy mode with a `[conduction]` section.

use nalgebra::SVector;

#[derive(Clone, Copy, Debug)]
pub struct Conduction {
    pub kappa: f64,
}

impl Conduction {
    pub const NAME: &'static str = "conduction";

    /// Contribution of neighbour j to Q_i (before the -kappa factor).
    #[inline]
    pub fn flux_pair<const D: usize>(
        m_j: f64,
        rho_i: f64,
        rho_j: f64,
        t_i: f64,
        t_j: f64,
        grad_w: &SVector<f64, D>,
    ) -> SVector<f64, D> {
        grad_w * (m_j / (0.5 * (rho_i + rho_j)) * (t_j - t_i))
    }

    /// du/dt per unit m_j from the two fluxes Q/rho^2.
    #[inline]
    pub fn heating_pair<const D: usize>(q_i: &SVector<f64, D>, q_j: &SVector<f64, D>, grad_w: &SVector<f64, D>) -> f64 {
        -(q_i + q_j).dot(grad_w)
    }
}
