//! The smoothing kernels (docs/model.md §1) for any dimension D in 2..=3, with
//! support radius h (zero at r >= h). The same functions serve the short
//! kernel (h) and the long one (H = 2h); `material.kernel` picks the shape:
//!
//! - Lucy quartic (the paper): `W = a_d (1 + 3q)(1 - q)^3`, q = r/h.
//! - Wendland C2: `W = w_d (1 + 4q)(1 - q)^4`. It is positive definite in 2D
//!   and 3D (its Fourier transform is positive), where Lucy is not in 2D, so
//!   it has no pairing instability at any neighbour number (Dehnen & Aly 2012).

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The kernel's shape (`material.kernel`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum KernelShape {
    /// Lucy quartic: the paper's and SPAC's kernel.
    #[default]
    Lucy,
    /// Wendland C2.
    Wendland,
}

impl KernelShape {
    pub fn name(self) -> &'static str {
        match self {
            KernelShape::Lucy => "lucy",
            KernelShape::Wendland => "wendland",
        }
    }
}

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

/// Normalisation constant w_d of the Wendland C2 kernel (1 + 4q)(1 - q)^4
/// for support radius `h` (the 2D/3D form; 1D has another polynomial).
#[inline]
pub fn wendland_norm<const D: usize>(h: f64) -> f64 {
    match D {
        2 => 7.0 / (PI * h * h),
        3 => 21.0 / (2.0 * PI * h * h * h),
        _ => unreachable!("the Wendland C2 kernel is defined here for 2 and 3 dimensions, not {D}"),
    }
}

/// W(r, h) of the Lucy kernel.
#[inline]
pub fn lucy_w<const D: usize>(r: f64, h: f64) -> f64 {
    let q = r / h;
    if q >= 1.0 {
        return 0.0;
    }
    let one_minus = 1.0 - q;
    lucy_norm::<D>(h) * (1.0 + 3.0 * q) * one_minus * one_minus * one_minus
}

/// dW/dr of the Lucy kernel (negative inside the support). grad_i W_ij = (x_ij / r) dW/dr.
#[inline]
pub fn lucy_dwdr<const D: usize>(r: f64, h: f64) -> f64 {
    let q = r / h;
    if q >= 1.0 {
        return 0.0;
    }
    let one_minus = 1.0 - q;
    -12.0 * lucy_norm::<D>(h) * q * one_minus * one_minus / h
}

/// W(r, h) of the Wendland C2 kernel.
#[inline]
pub fn wendland_w<const D: usize>(r: f64, h: f64) -> f64 {
    let q = r / h;
    if q >= 1.0 {
        return 0.0;
    }
    let one_minus = 1.0 - q;
    wendland_norm::<D>(h) * (1.0 + 4.0 * q) * one_minus * one_minus * one_minus * one_minus
}

/// dW/dr of the Wendland C2 kernel: -20 w_d q (1 - q)^3 / h.
#[inline]
pub fn wendland_dwdr<const D: usize>(r: f64, h: f64) -> f64 {
    let q = r / h;
    if q >= 1.0 {
        return 0.0;
    }
    let one_minus = 1.0 - q;
    -20.0 * wendland_norm::<D>(h) * q * one_minus * one_minus * one_minus / h
}

/// W(r, h) of either shape, for any dimension the scene allows (2 or 3):
/// the set-up's lattice sums call this one.
pub fn w_of(shape: KernelShape, dimension: usize, r: f64, h: f64) -> f64 {
    match (shape, dimension) {
        (KernelShape::Lucy, 2) => lucy_w::<2>(r, h),
        (KernelShape::Lucy, _) => lucy_w::<3>(r, h),
        (KernelShape::Wendland, 2) => wendland_w::<2>(r, h),
        (KernelShape::Wendland, _) => wendland_w::<3>(r, h),
    }
}

/// A kernel with its shape, support radius and normalisation precomputed:
/// the hot loops call this one so that the normalisation is not recomputed
/// per pair. The shape is a field, not a type parameter: one `match` per
/// pair, which the branch predictor takes for free (it never changes in a run).
#[derive(Clone, Copy, Debug)]
pub struct Kernel<const D: usize> {
    pub shape: KernelShape,
    pub h: f64,
    inv_h: f64,
    norm: f64,
    /// dW/dr / r = grad_coeff (1 - q)^2 (Lucy: -12 a_d / h^2) or
    /// grad_coeff (1 - q)^3 (Wendland: -20 w_d / h^2).
    grad_coeff: f64,
}

impl<const D: usize> Kernel<D> {
    pub fn new(shape: KernelShape, h: f64) -> Self {
        let (norm, grad) = match shape {
            KernelShape::Lucy => (lucy_norm::<D>(h), -12.0),
            KernelShape::Wendland => (wendland_norm::<D>(h), -20.0),
        };
        Self {
            shape,
            h,
            inv_h: 1.0 / h,
            norm,
            grad_coeff: grad * norm / (h * h),
        }
    }

    /// The Lucy kernel of support h (the paper's).
    pub fn lucy(h: f64) -> Self {
        Self::new(KernelShape::Lucy, h)
    }

    /// dW/dr (negative inside the support).
    #[inline]
    pub fn dwdr(&self, r: f64) -> f64 {
        self.dwdr_over_r(r) * r
    }

    /// W at r = 0 (the self term of the density sum).
    #[inline]
    pub fn w0(&self) -> f64 {
        self.norm
    }

    #[inline]
    pub fn w(&self, r: f64) -> f64 {
        if r >= self.h {
            return 0.0;
        }
        self.w_inside(r)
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
        // Left to right, as before the shape became a choice: Lucy's bits are unchanged.
        match self.shape {
            KernelShape::Lucy => self.norm * (1.0 + 3.0 * q) * one_minus * one_minus * one_minus,
            KernelShape::Wendland => self.norm * (1.0 + 4.0 * q) * one_minus * one_minus * one_minus * one_minus,
        }
    }

    /// `dwdr_over_r_inside` of a block of distances (the shape matched
    /// once per block, so the loop is vector code); the same bits per entry.
    /// An entry outside the support gets the polynomial's value there, which
    /// the caller masks.
    #[inline]
    pub fn dwdr_over_r_of_block<const N: usize>(&self, r: &[f64; N]) -> [f64; N] {
        let one_minus = r.map(|r| 1.0 - r * self.inv_h);
        match self.shape {
            KernelShape::Lucy => one_minus.map(|o| lucy_gradient(self.grad_coeff, o)),
            KernelShape::Wendland => one_minus.map(|o| wendland_gradient(self.grad_coeff, o)),
        }
    }

    /// `dwdr_over_r_inside` of each of `r` into `out` (the shape matched once,
    /// so the loop is vector code); the same bits per entry.
    #[inline]
    pub fn dwdr_over_r_of_slice(&self, r: &[f64], out: &mut [f64]) {
        let pairs = out.iter_mut().zip(r);
        match self.shape {
            KernelShape::Lucy => pairs.for_each(|(g, &r)| *g = lucy_gradient(self.grad_coeff, 1.0 - r * self.inv_h)),
            KernelShape::Wendland => {
                pairs.for_each(|(g, &r)| *g = wendland_gradient(self.grad_coeff, 1.0 - r * self.inv_h))
            }
        }
    }

    /// `dwdr_over_r` for a pair already known to be inside the support.
    #[inline]
    pub fn dwdr_over_r_inside(&self, r: f64) -> f64 {
        debug_assert!(r < self.h);
        let one_minus = 1.0 - r * self.inv_h;
        match self.shape {
            KernelShape::Lucy => lucy_gradient(self.grad_coeff, one_minus),
            KernelShape::Wendland => wendland_gradient(self.grad_coeff, one_minus),
        }
    }
}

/// dW/dr / r of the Lucy kernel inside its support, from its coefficient and
/// o = 1 - r/h: the one place the formula is written (the single, block and
/// slice forms above all call it, so they give the same bits).
#[inline(always)]
fn lucy_gradient(grad_coeff: f64, o: f64) -> f64 {
    grad_coeff * o * o
}

/// `lucy_gradient` for the Wendland C2 kernel.
#[inline(always)]
fn wendland_gradient(grad_coeff: f64, o: f64) -> f64 {
    grad_coeff * o * o * o
}
