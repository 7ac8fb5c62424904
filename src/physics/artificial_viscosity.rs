//! Monaghan beta artificial viscosity (docs/model.md §7; the paper's eq. 13 with
//! its typos fixed: means, not differences). Only approaching pairs:
//!   phi_ij = h_ij (v_ij . x_ij) / (r_ij^2 + (0.1 h_ij)^2),  Pi_ij = beta phi_ij^2 / rho_ij

use nalgebra::SVector;

/// Scene section `[artificial_viscosity]`.
#[derive(Clone, Copy, Debug)]
pub struct ArtificialViscosity {
    pub beta: f64,
}

impl ArtificialViscosity {
    pub const NAME: &'static str = "artificial_viscosity";

    /// Pi_ij (units of p/rho^2), zero for receding pairs. Symmetric in i, j bit
    /// for bit: v_ij . x_ij == v_ji . x_ji and the means commute.
    #[inline]
    pub fn pair<const D: usize>(
        &self,
        h_ij: f64,
        v_ij: &SVector<f64, D>,
        x_ij: &SVector<f64, D>,
        r2: f64,
        rho_i: f64,
        rho_j: f64,
    ) -> f64 {
        let approach = v_ij.dot(x_ij);
        if approach >= 0.0 {
            return 0.0;
        }
        let eps = 0.1 * h_ij;
        // beta phi^2 / rho_ij with one division (phi's denominator squared
        // times the mean density): the pair loop's most expensive term.
        let denominator = r2 + eps * eps;
        let numerator = h_ij * approach;
        let rho_sum = rho_i + rho_j;
        2.0 * self.beta * numerator * numerator / (denominator * denominator * rho_sum)
    }
}
