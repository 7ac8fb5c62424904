//! Lucy quartic kernel (docs/model.md §1) for any dimension D in 1..=3.
//!
//! `W(r,h) = a_d (1 + 3q)(1 - q)^3` for `q = r/h < 1`, zero beyond. The same
//! functions serve the short kernel (h) and the long one (H = 2h).

use std::f64::consts::PI;

/// Normalisation constant a_d of the Lucy kernel for support radius `h`.
#[inline]
pub fn lucy_norm<const D: usize>(h: f64) -> f64 {
    match D {
        1 => 5.0 / (4.0 * h),
        2 => 5.0 / (PI * h * h),
        3 => 105.0 / (16.0 * PI * h * h * h),
        _ => unreachable!("dimension {D} is not supported (the scene parser allows 2 and 3)"),
    }
}

/// W(r, h).
#[inline]
pub fn lucy_w<const D: usize>(r: f64, h: f64) -> f64 {
    let q = r / h;
    if q >= 1.0 {
        return 0.0;
    }
    let one_minus = 1.0 - q;
    lucy_norm::<D>(h) * (1.0 + 3.0 * q) * one_minus * one_minus * one_minus
}

/// dW/dr (negative inside the support). grad_i W_ij = (x_ij / r) dW/dr.
#[inline]
pub fn lucy_dwdr<const D: usize>(r: f64, h: f64) -> f64 {
    let q = r / h;
    if q >= 1.0 {
        return 0.0;
    }
    let one_minus = 1.0 - q;
    -12.0 * lucy_norm::<D>(h) * q * one_minus * one_minus / h
}

/// A kernel with its support radius and normalisation precomputed: the hot
/// loops call this one so that the normalisation is not recomputed per pair.
#[derive(Clone, Copy, Debug)]
pub struct Lucy<const D: usize> {
    pub h: f64,
    inv_h: f64,
    norm: f64,
    /// -12 a_d / h^2: dW/dr / r = grad_coeff (1 - q)^2.
    grad_coeff: f64,
}

impl<const D: usize> Lucy<D> {
    pub fn new(h: f64) -> Self {
        let norm = lucy_norm::<D>(h);
        Self {
            h,
            inv_h: 1.0 / h,
            norm,
            grad_coeff: -12.0 * norm / (h * h),
        }
    }

    /// W at r = 0 (the self term of the density sum).
    #[inline]
    pub fn w0(&self) -> f64 {
        self.norm
    }

    #[inline]
    pub fn w(&self, r: f64) -> f64 {
        let q = r * self.inv_h;
        if q >= 1.0 {
            return 0.0;
        }
        let one_minus = 1.0 - q;
        self.norm * (1.0 + 3.0 * q) * one_minus * one_minus * one_minus
    }

    /// dW/dr divided by r, so that grad_i W_ij = x_ij * dwdr_over_r(r).
    /// It is finite at r -> 0 (the kernel is flat there), so coincident
    /// particles feel no singular force.
    #[inline]
    pub fn dwdr_over_r(&self, r: f64) -> f64 {
        if r >= self.h {
            return 0.0;
        }
        self.dwdr_over_r_inside(r)
    }

    /// `w` for a pair already known to be inside the support (r < h): the
    /// hot loops test r^2 < h^2 once and skip the test here.
    #[inline]
    pub fn w_inside(&self, r: f64) -> f64 {
        debug_assert!(r < self.h);
        let q = r * self.inv_h;
        let one_minus = 1.0 - q;
        self.norm * (1.0 + 3.0 * q) * one_minus * one_minus * one_minus
    }

    /// `dwdr_over_r` for a pair already known to be inside the support.
    #[inline]
    pub fn dwdr_over_r_inside(&self, r: f64) -> f64 {
        debug_assert!(r < self.h);
        let one_minus = 1.0 - r * self.inv_h;
        self.grad_coeff * one_minus * one_minus
    }
}
