//! Particle shifting: Fickian regularisation of the particle arrangement
//! (Lind, Xu, Stansby & Rogers 2012, J. Comput. Phys. 231, 1499;
//! docs/model.md §27). Scene section `[shifting]`.
//!
//! After the closing half kick of every step each owned fluid particle is
//! moved down the gradient of the particle concentration, as if the
//! particles diffused from where they crowd to where they are sparse:
//!
//!   C_i      = sum_j (m_j / rho_j) W_ij(h)          (j = i included)
//!   grad C_i = sum_j (m_j / rho_j) grad_i W_ij(h)   (the self term is zero)
//!   dr_i     = -A h^2 grad C_i,  |dr_i| <= f h      (A `coefficient`, f `max_fraction`)
//!
//! over the fluid neighbours with r < h, with the densities of the step's
//! pass 1 (owned and ghosts) at the positions the forces were evaluated at.
//! A perfect lattice has grad C = 0 (by symmetry) and is not moved; a
//! clumped or stretched arrangement is evened out a little every step.
//!
//! Free surface: the kernel sum is truncated outside the drop, so C falls
//! below its bulk value (about 1) and grad C points into the liquid there:
//! the shift of a surface particle points outward, and left alone it would
//! push the surface layer out against the surface tension. Particles with
//! C_i < `surface` (default 0.9) are therefore not shifted at all, the
//! simplest form of the free-surface treatment of Lind et al. (who restrict
//! the shift near the surface rather than switch it off). The layer just
//! inside still is shifted, toward the surface.
//!
//! What it does not conserve: the shift moves positions without a force and
//! leaves velocities (and u) alone, so momentum is untouched, but the centre
//! of mass, the angular momentum and the energy (through the densities of
//! the moved particles) are not conserved: sum_i m_i dr_i is not zero in
//! general (the pair terms are not antisymmetric: (m_j/rho_j) grad_i W_ij
//! against (m_i/rho_i) grad_j W_ji; and surface particles are not moved).
//! `tests/physics/shifting.rs` measures both on a small drop.
//!
//! Per step, not per time: over a time t the particles move about
//! (t/dt) A h^2 |grad C|, a diffusivity A h^2/dt (6.25 at A 0.01, h 2.5,
//! dt 0.01). At A = 0.01 the formation drop heats up markedly
//! (docs/model.md §27 has the measured numbers).
//!
//! Determinism: the shift is a gather over the canonical neighbour order,
//! computed from the state of the step alone, and nothing is stored between
//! steps, so every rank count and a restart give the same bits.

use nalgebra::SVector;

/// Scene section `[shifting]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shifting {
    /// A: the shift is -A h^2 grad C per step (dimensionless).
    pub coefficient: f64,
    /// The largest shift per step, as a fraction of h.
    pub max_fraction: f64,
    /// Particles with C below this are at the free surface and not shifted.
    pub surface: f64,
}

impl Shifting {
    pub const NAME: &'static str = "shifting";

    /// The pair term (m_j / rho_j) W_ij of C_i.
    #[inline]
    pub fn concentration_pair(m_j: f64, rho_j: f64, w: f64) -> f64 {
        m_j / rho_j * w
    }

    /// The pair term (m_j / rho_j) grad_i W_ij of grad C_i.
    #[inline]
    pub fn gradient_pair<const D: usize>(m_j: f64, rho_j: f64, grad_w: &SVector<f64, D>) -> SVector<f64, D> {
        grad_w * (m_j / rho_j)
    }

    /// The shift of a particle with concentration C and gradient grad C,
    /// smoothing length h: zero at the free surface (C < `surface`, or C
    /// not a number), else -A h^2 grad C cut to the length `max_fraction` h.
    #[inline]
    pub fn shift<const D: usize>(&self, h: f64, concentration: f64, gradient: &SVector<f64, D>) -> SVector<f64, D> {
        if !(concentration >= self.surface) {
            return SVector::zeros();
        }
        let dr = gradient * (-self.coefficient * h * h);
        let length = dr.norm();
        let limit = self.max_fraction * h;
        if length > limit {
            dr * (limit / length)
        } else {
            dr
        }
    }
}
