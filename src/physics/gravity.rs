//! Uniform gravity, scene section `[gravity]`: along -y (axis 1), or tilted
//! by `incline` degrees in the x-y plane as on a wall inclined downhill
//! towards +x (a drop on an inclined wall, docs/model.md, the wetting wall).
//!   dv_i/dt += g (sin alpha, -cos alpha);  potential energy m g (y cos alpha - x sin alpha).

use nalgebra::SVector;

#[derive(Clone, Copy, Debug)]
pub struct Gravity {
    pub g: f64,
    /// The tilt alpha in radians (0: along -y).
    pub incline: f64,
}

impl Gravity {
    pub const NAME: &'static str = "gravity";

    /// Add the acceleration to `acc`. Without a tilt only the y component is
    /// touched, so an untilted scene's arithmetic is that of plain -g e_y.
    #[inline]
    pub fn accelerate<const D: usize>(&self, acc: &mut SVector<f64, D>) {
        if self.incline == 0.0 {
            acc[1] -= self.g;
        } else {
            acc[0] += self.g * self.incline.sin();
            acc[1] -= self.g * self.incline.cos();
        }
    }

    /// Potential energy of mass m at x.
    #[inline]
    pub fn potential<const D: usize>(&self, m: f64, x: &SVector<f64, D>) -> f64 {
        if self.incline == 0.0 {
            m * self.g * x[1]
        } else {
            m * self.g * (x[1] * self.incline.cos() - x[0] * self.incline.sin())
        }
    }

    /// The component along -y (the fall onto the wall).
    pub fn normal(&self) -> f64 {
        self.g * self.incline.cos()
    }
}
