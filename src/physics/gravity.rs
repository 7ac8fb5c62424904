//! Uniform gravity along -y (axis 1), scene section `[gravity]`.
//!   dv_i/dt += -g e_y;  potential energy m g y.

#[derive(Clone, Copy, Debug)]
pub struct Gravity {
    pub g: f64,
}

impl Gravity {
    pub const NAME: &'static str = "gravity";
}
