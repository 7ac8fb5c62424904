//! `[domain]`: the box the fluid must stay in.

use super::checks::{err, vector, within_reach};
use crate::scene::schema::DomainBox;
use crate::scene::SceneError;

/// Check the box of a `d`-dimensional scene with smoothing length `h`.
pub(super) fn domain(dom: &DomainBox, d: usize, h: f64) -> Result<(), SceneError> {
    vector("domain.min", &dom.min, d)?;
    vector("domain.max", &dom.max, d)?;
    within_reach("domain.min", &dom.min, h)?;
    within_reach("domain.max", &dom.max, h)?;
    if dom.min.iter().zip(&dom.max).any(|(a, b)| !(a < b)) {
        return Err(err(
            "domain",
            "min is not below max on every axis".into(),
            "domain.min[k] < domain.max[k]",
        ));
    }
    Ok(())
}
