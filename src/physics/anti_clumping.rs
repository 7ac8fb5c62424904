//! Fluid-fluid anti-clumping core ("strong repulsion at small separation",
//! paper §2.3; docs/model.md §8 **choice**: a Hoover core with s = 0.7, c_r = 1.5,
//! zero at the liquid's neighbour spacing of about 0.76, so it acts only when
//! particles crowd). Scene section `[anti_clumping]`.

use super::core::HooverCore;

#[derive(Clone, Copy, Debug)]
pub struct AntiClumping {
    pub core: HooverCore,
}

impl AntiClumping {
    pub const NAME: &'static str = "anti_clumping";
}
