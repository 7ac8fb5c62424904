//! `[material]`: the vdW constants, the kernels' smoothing lengths and the
//! temperature, and the liquid they give (its density at zero pressure and
//! the window of lattice spacings that make a liquid).

use super::checks::{err, positive};
use crate::kernel::KernelShape;
use crate::physics::eos::VdwEos;
use crate::scene::init::lattice_density;
use crate::scene::schema::Material;
use crate::scene::SceneError;

/// What a valid `[material]` gives the later checks.
pub(super) struct Liquid {
    pub eos: VdwEos,
    /// The critical temperature T_c.
    pub critical_temperature: f64,
    /// Density of the free liquid at T0 (zero pressure).
    pub rho_liquid: f64,
}

/// Check `[material]` and find its liquid.
pub(super) fn material(m: &Material) -> Result<Liquid, SceneError> {
    for (key, v) in [
        ("material.a", m.a),
        ("material.b", m.b),
        ("material.k", m.k),
        ("material.mass", m.mass),
        ("material.h", m.h),
    ] {
        positive(key, v)?;
    }
    let h_long = m.h_long();
    if !(h_long > m.h) || !h_long.is_finite() {
        return Err(err(
            "material.h_long",
            format!("H = {h_long} is not larger than h = {}", m.h),
            "h_long > h (the paper uses H = 2h; H = h gives no stable drop)",
        ));
    }
    let eos = VdwEos {
        a: m.a,
        b: m.b,
        k: m.k,
        continued_above: m.continued_above,
    };
    let t_c = eos.critical_temperature();
    if !(m.temperature > 0.0 && m.temperature < t_c) {
        return Err(err(
            "material.temperature",
            format!(
                "T = {} is not below the critical temperature T_c = {t_c:.5}",
                m.temperature
            ),
            &format!("0 < T < {t_c:.5} (T_c = 8a/(27bk))"),
        ));
    }
    let rho_liquid = eos.zero_pressure_liquid_density(m.temperature).ok_or_else(|| {
        err(
            "material.temperature",
            format!("no liquid at zero pressure exists at T = {}", m.temperature),
            "a temperature at which the vdW liquid is stable in vacuum (e.g. 0.3-0.6 for a = 2, b = 0.5)",
        )
    })?;
    if let Some(fraction) = m.continued_above {
        let liquid_fraction = rho_liquid * m.b;
        if !(fraction > liquid_fraction && fraction < 1.0) {
            return Err(err(
                "material.continued_above",
                format!("{fraction} is not between the liquid's b rho_l = {liquid_fraction:.4} at T {} and 1", m.temperature),
                "a fraction of the pole 1/b above the free liquid's density and below 1 (e.g. 0.95), so that the liquid's equilibrium is unchanged",
            ));
        }
    }
    Ok(Liquid {
        eos,
        critical_temperature: t_c,
        rho_liquid,
    })
}

/// The spacings whose lattice density lies between the liquid spinodal and
/// 0.99 of the pole: (smallest, largest) allowed spacing.
pub fn liquid_spacing_window(
    dimension: usize,
    eos: &VdwEos,
    temperature: f64,
    h: f64,
    mass: f64,
    kernel: KernelShape,
) -> Option<(f64, f64)> {
    let spinodal = eos.liquid_spinodal(temperature)?;
    let pole = 0.99 * eos.pole_density();
    let density = |s: f64| lattice_density(dimension, s, h, mass, kernel);
    // The lattice density falls monotonically with spacing in this range.
    let solve = |target: f64| {
        let (mut lo, mut hi) = (0.05 * h, h);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if density(mid) > target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    Some((solve(pole), solve(spinodal)))
}
