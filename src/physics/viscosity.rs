//! Physical viscous stress (docs/model.md §6), short kernel:
//!   L_i = (1/rho_i) sum_j m_j (v_j - v_i) (x) grad_i W_ij,  D_i = tr L_i
//!   e_i = (L_i + L_i^T)/2 - (D_i/d) I
//!   P_i = (p_s,i - eta_v D_i) I - 2 eta e_i
//! The pair sum that applies P_i lives in `pressure.rs` (tensor form).

use nalgebra::{SMatrix, SVector};

/// Scene section `[viscosity]`.
#[derive(Clone, Copy, Debug)]
pub struct Viscosity {
    /// Shear viscosity eta.
    pub shear: f64,
    /// Bulk viscosity eta_v.
    pub bulk: f64,
}

impl Viscosity {
    pub const NAME: &'static str = "viscosity";

    /// Velocity-gradient contribution of neighbour j (before the 1/rho_i factor).
    #[inline]
    pub fn gradient_pair<const D: usize>(
        m_j: f64,
        v_ji: &SVector<f64, D>,
        grad_w: &SVector<f64, D>,
    ) -> SMatrix<f64, D, D> {
        (v_ji * m_j) * grad_w.transpose()
    }

    /// Pressure tensor from the repulsive pressure and the velocity gradient L.
    #[inline]
    pub fn pressure_tensor<const D: usize>(&self, p_s: f64, grad_v: &SMatrix<f64, D, D>) -> SMatrix<f64, D, D> {
        let div = grad_v.trace();
        let mut shear_rate = (grad_v + grad_v.transpose()) * 0.5;
        for d in 0..D {
            shear_rate[(d, d)] -= div / D as f64;
        }
        let mut p = shear_rate * (-2.0 * self.shear);
        for d in 0..D {
            p[(d, d)] += p_s - self.bulk * div;
        }
        p
    }
}
