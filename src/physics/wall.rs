//! Hydrophobic wall: fixed particles that act on fluid only through a Hoover
//! core (paper §4: c_r = 1.5, sigma = 1). Wall particles add no density and no
//! attraction, so the missing attraction plus the core make the wall
//! hydrophobic. Scene section `[wall]`; geometry and the barrier check are in
//! `scene/wall.rs`.

use super::core::HooverCore;

#[derive(Clone, Copy, Debug)]
pub struct Wall {
    pub core: HooverCore,
}

impl Wall {
    pub const NAME: &'static str = "wall";
}
