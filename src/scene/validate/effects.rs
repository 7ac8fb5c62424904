//! The effects' sections: `[viscosity]`, `[artificial_viscosity]`,
//! `[anti_clumping]`, `[conduction]`, `[thermostat]`, `[pair_noise]`, `[shifting]` and `[gravity]`
//! (`[wall]` has its own file).

use super::checks::{err, non_negative, positive};
use crate::scene::schema::Scene;
use crate::scene::SceneError;

/// Every effect but `[wall]` and `[gravity]`, for smoothing length `h` and
/// critical temperature `t_c`.
pub(super) fn effects(scene: &Scene, h: f64, t_c: f64) -> Result<(), SceneError> {
    if let Some(v) = &scene.viscosity {
        if v.shear.is_some() && v.kinematic.is_some() {
            return Err(err(
                "viscosity",
                "sets both shear and kinematic".into(),
                "one of viscosity.shear (eta) or viscosity.kinematic (nu)",
            ));
        }
        if let Some(s) = v.shear {
            non_negative("viscosity.shear", s)?;
        }
        if let Some(k) = v.kinematic {
            non_negative("viscosity.kinematic", k)?;
        }
        non_negative("viscosity.bulk", v.bulk)?;
    }
    if let Some(av) = &scene.artificial_viscosity {
        non_negative("artificial_viscosity.beta", av.beta)?;
    }
    if let Some(ac) = &scene.anti_clumping {
        non_negative("anti_clumping.strength", ac.strength)?;
        positive("anti_clumping.range", ac.range)?;
        if ac.range > h {
            return Err(err(
                "anti_clumping.range",
                format!("{} is larger than h = {}", ac.range, h),
                "0 < range <= h",
            ));
        }
    }
    if let Some(c) = &scene.conduction {
        non_negative("conduction.kappa", c.kappa)?;
        if scene.thermostat.is_some() {
            return Err(err(
                "conduction",
                "has no effect with [thermostat] (isothermal mode holds T fixed)".into(),
                "[conduction] only in energy mode: remove [conduction] or [thermostat]",
            ));
        }
    }
    if let Some(t) = &scene.thermostat {
        if let Some(temp) = t.temperature {
            if !(temp > 0.0 && temp < t_c) {
                return Err(err(
                    "thermostat.temperature",
                    format!("T = {temp} is not in (0, T_c)"),
                    &format!("0 < T < {t_c:.5}"),
                ));
            }
        }
    }
    if let Some(n) = &scene.pair_noise {
        positive("pair_noise.temperature", n.temperature)?;
        positive("pair_noise.friction", n.friction)?;
        if scene.thermostat.is_none() {
            return Err(err(
                "pair_noise",
                "needs isothermal mode: the noise is a thermostat of the particles' motion and does not conserve energy".into(),
                "[pair_noise] together with [thermostat], or remove [pair_noise]",
            ));
        }
    }
    if let Some(s) = &scene.shifting {
        within(
            "shifting.coefficient",
            s.coefficient,
            0.5,
            "0 < A <= 0.5 (the shift per step is -A h^2 grad C)",
        )?;
        within(
            "shifting.max_fraction",
            s.max_fraction,
            0.5,
            "0 < max_fraction <= 0.5 (the largest shift per step in units of h)",
        )?;
        within(
            "shifting.surface",
            s.surface,
            1.0,
            "0 < surface <= 1 (the concentration C below which a particle is not shifted; the bulk has C about 1)",
        )?;
    }
    Ok(())
}

/// `[gravity]`.
pub(super) fn gravity(scene: &Scene) -> Result<(), SceneError> {
    if let Some(g) = &scene.gravity {
        if let Some(gv) = g.g {
            non_negative("gravity.g", gv)?;
        }
        if !(0.0..=90.0).contains(&g.incline) {
            return Err(err(
                "gravity.incline",
                format!("{} is not in [0, 90]", g.incline),
                "a tilt in degrees from 0 (gravity along -y) to 90 (a body force along +x)",
            ));
        }
    }
    Ok(())
}

/// A value in (0, max], or the one-line error naming the key and the range.
fn within(key: &str, value: f64, max: f64, allowed: &str) -> Result<(), SceneError> {
    if value > 0.0 && value <= max {
        Ok(())
    } else {
        Err(err(key, format!("{value} is not in (0, {max}]"), allowed))
    }
}
