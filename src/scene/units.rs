//! Physical units by dimensionless groups (docs/model.md §18, §24 item 1).
//!
//! A scene's `[units]` names a physical drop (liquid, diameter, speed). The
//! reduced speed, gravity and viscosity follow from matching the real drop's
//! Weber, Reynolds and Bond numbers with the model's own surface tension
//! gamma(T, h), and the length and time units follow from those.

use super::SceneError;

/// Model surface tension in reduced units, by (dimension, T, h).
///
/// Measured by the Laplace case of `scripts/validate.sh laplace` (docs/
/// validation.md): 2D drops of 392-3196 particles relaxed at T with the
/// beta viscosity and the anti-clumping core, centre pressure against 1/R,
/// gamma = the slope (R^2 >= 0.97 for every entry). The reference code's
/// fit recorded in docs/model.md §24 was 3.0 at (T 0.4, h 2.5); ours is 2.30.
/// A second static measure, the excess free energy per perimeter, gives
/// 2.61 there (docs/validation.md); the small-amplitude oscillation's
/// period implies about 5 (the same page says why that one is not used).
/// 3D has no entry yet: a 3D scene with `[units]` must give `units.model_surface_tension`.
pub const SURFACE_TENSION_TABLE: &[(usize, f64, f64, f64)] = &[
    (2, 0.3, 2.5, 2.98),
    (2, 0.4, 2.5, 2.30),
    (2, 0.5, 2.5, 1.88),
    (2, 0.3, 3.0, 3.70),
    (2, 0.4, 3.0, 2.94),
    (2, 0.5, 3.0, 2.27),
];

/// Look the model's gamma up for this dimension, temperature and h.
pub fn model_surface_tension(dimension: usize, temperature: f64, h: f64) -> Option<f64> {
    SURFACE_TENSION_TABLE
        .iter()
        .find(|(d, t, hh, _)| *d == dimension && (t - temperature).abs() < 1e-9 && (hh - h).abs() < 1e-9)
        .map(|e| e.3)
}

/// SI value of a "value unit" string for the quantity `kind`.
pub fn parse_quantity(key: &str, text: &str, kind: Quantity) -> Result<f64, SceneError> {
    let allowed = kind.allowed();
    let bad = |what: &str| SceneError::new(key, what, allowed);
    let mut parts = text.split_whitespace();
    let number = parts.next().ok_or_else(|| bad("empty quantity"))?;
    let unit = parts.next().unwrap_or("");
    if parts.next().is_some() {
        return Err(bad(&format!("'{text}' is not 'value unit'")));
    }
    let value: f64 = number
        .parse()
        .map_err(|_| bad(&format!("'{number}' is not a number")))?;
    if !value.is_finite() || value <= 0.0 {
        return Err(bad(&format!("'{text}' must be positive")));
    }
    let scale = kind
        .units()
        .iter()
        .find(|(name, _)| *name == unit)
        .map(|u| u.1)
        .ok_or_else(|| bad(&format!("unknown unit '{unit}'")))?;
    Ok(value * scale)
}

#[derive(Clone, Copy, Debug)]
pub enum Quantity {
    Length,
    Speed,
    Time,
    Density,
    SurfaceTension,
    KinematicViscosity,
    Acceleration,
}

impl Quantity {
    fn units(self) -> &'static [(&'static str, f64)] {
        match self {
            Quantity::Length => &[("m", 1.0), ("mm", 1e-3), ("um", 1e-6), ("µm", 1e-6), ("nm", 1e-9)],
            Quantity::Speed => &[("m/s", 1.0), ("mm/s", 1e-3), ("cm/s", 1e-2)],
            Quantity::Time => &[("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("µs", 1e-6)],
            Quantity::Density => &[("kg/m^3", 1.0), ("g/cm^3", 1e3)],
            Quantity::SurfaceTension => &[("N/m", 1.0), ("mN/m", 1e-3)],
            Quantity::KinematicViscosity => &[("m^2/s", 1.0), ("mm^2/s", 1e-6), ("cSt", 1e-6)],
            Quantity::Acceleration => &[("m/s^2", 1.0)],
        }
    }

    fn allowed(self) -> &'static str {
        match self {
            Quantity::Length => "a positive 'value unit' with unit m, mm, um or nm, e.g. \"2.8 mm\"",
            Quantity::Speed => "a positive 'value unit' with unit m/s, cm/s or mm/s, e.g. \"0.8 m/s\"",
            Quantity::Time => "a positive 'value unit' with unit s, ms or us, e.g. \"56 ms\"",
            Quantity::Density => "a positive 'value unit' with unit kg/m^3 or g/cm^3",
            Quantity::SurfaceTension => "a positive 'value unit' with unit N/m or mN/m",
            Quantity::KinematicViscosity => "a positive 'value unit' with unit m^2/s, mm^2/s or cSt",
            Quantity::Acceleration => "a positive 'value unit' with unit m/s^2",
        }
    }
}

/// Physical properties of a named liquid (SI): density, surface tension, kinematic viscosity.
pub fn liquid_properties(name: &str) -> Option<(f64, f64, f64)> {
    match name {
        // Water at 20 C.
        "water" => Some((998.0, 0.0728, 1.0e-6)),
        _ => None,
    }
}

/// The result of the mapping: reduced values and the unit scales.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitMap {
    /// Metres per reduced length unit.
    pub length: f64,
    /// Seconds per reduced time unit.
    pub time: f64,
    pub speed: f64,
    pub gravity: f64,
    pub kinematic_viscosity: f64,
    pub weber: f64,
    pub reynolds: f64,
    pub bond: f64,
    pub model_surface_tension: f64,
    pub reduced_diameter: f64,
}

/// Match We, Re and Bo of a physical drop with a reduced drop of diameter
/// `reduced_diameter` and density `rho_liquid`, surface tension `gamma`.
#[allow(clippy::too_many_arguments)]
pub fn match_groups(
    phys_diameter: f64,
    phys_speed: f64,
    phys_density: f64,
    phys_gamma: f64,
    phys_nu: f64,
    phys_g: f64,
    reduced_diameter: f64,
    rho_liquid: f64,
    gamma: f64,
) -> UnitMap {
    let weber = phys_density * phys_speed * phys_speed * phys_diameter / phys_gamma;
    let reynolds = phys_speed * phys_diameter / phys_nu;
    let radius = 0.5 * phys_diameter;
    let bond = phys_density * phys_g * radius * radius / phys_gamma;
    let speed = (weber * gamma / (rho_liquid * reduced_diameter)).sqrt();
    let length = phys_diameter / reduced_diameter;
    let time = length / (phys_speed / speed);
    let reduced_radius = 0.5 * reduced_diameter;
    UnitMap {
        length,
        time,
        speed,
        gravity: bond * gamma / (rho_liquid * reduced_radius * reduced_radius),
        kinematic_viscosity: speed * reduced_diameter / reynolds,
        weber,
        reynolds,
        bond,
        model_surface_tension: gamma,
        reduced_diameter,
    }
}
