//! Short-range repulsive pressure p_s with kernel h (docs/model.md §3, §10): the
//! base hydrodynamics every scene has. The viscous stress of `viscosity.rs`
//! and the beta term of `artificial_viscosity.rs` enter through the same pair
//! sum, so this file holds the pair functions for the isotropic and the full
//! tensor case.
//!
//!   dv_i/dt += - m_j (P_i/rho_i^2 + P_j/rho_j^2 + Pi_ij I) . grad_i W_ij(h)
//!   du_i/dt += 1/2 m_j (P_i/rho_i^2 + P_j/rho_j^2 + Pi_ij I) : (v_ij (x) grad_i W_ij(h))

use nalgebra::{SMatrix, SVector};

/// The pair term without the neighbour mass, isotropic stress: returns
/// (acceleration per unit m_j, du/dt per unit m_j). `s_i`, `s_j` are
/// p/rho^2 of the two particles, `pi_ij` the artificial viscosity (0 if off).
/// Swapping i and j negates the acceleration bit for bit, since
/// `grad_j W_ji == -grad_i W_ij` exactly and the scalar sum is commutative.
#[inline]
pub fn isotropic_pair<const D: usize>(
    s_i: f64,
    s_j: f64,
    pi_ij: f64,
    v_ij: &SVector<f64, D>,
    grad_w: &SVector<f64, D>,
) -> (SVector<f64, D>, f64) {
    let coeff = (s_i + s_j) + pi_ij;
    let acc = grad_w * (-coeff);
    let du = 0.5 * coeff * v_ij.dot(grad_w);
    (acc, du)
}

/// The same pair term with full pressure tensors P/rho^2 (viscous stress on).
#[inline]
pub fn tensor_pair<const D: usize>(
    stress_i: &SMatrix<f64, D, D>,
    stress_j: &SMatrix<f64, D, D>,
    pi_ij: f64,
    v_ij: &SVector<f64, D>,
    grad_w: &SVector<f64, D>,
) -> (SVector<f64, D>, f64) {
    let mut a = stress_i + stress_j;
    for d in 0..D {
        a[(d, d)] += pi_ij;
    }
    let a_grad = a * grad_w;
    (-a_grad, 0.5 * v_ij.dot(&a_grad))
}
