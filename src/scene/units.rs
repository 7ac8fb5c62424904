//! Physical units by dimensionless groups (docs/model.md §18, §24 item 1).
//!
//! A scene's `[units]` names a physical drop (liquid, diameter, speed). The
//! reduced speed, gravity and viscosity follow from matching the real drop's
//! Weber, Reynolds and Bond numbers with the model's own surface tension
//! gamma(T, h), and the length and time units follow from those.

use super::SceneError;
use crate::kernel::KernelShape;
use std::sync::OnceLock;

/// One row of the model's surface-tension table: the model variant it was
/// measured with and its gamma.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceTension {
    pub dimension: usize,
    pub kernel: KernelShape,
    pub mass: f64,
    /// k T_n of `[pair_noise]`, 0 without it.
    pub noise_temperature: f64,
    pub temperature: f64,
    pub h: f64,
    pub gamma: f64,
}

impl SurfaceTension {
    /// The row's model variant in words, for messages and the log.
    pub fn describe(&self) -> String {
        let noise = if self.noise_temperature > 0.0 {
            format!(", pair noise k T_n {}", self.noise_temperature)
        } else {
            String::new()
        };
        format!(
            "(d {}, {} kernel, m {}{noise}, T {}, h {})",
            self.dimension,
            self.kernel.name(),
            self.mass,
            self.temperature,
            self.h
        )
    }
}

/// The table, as `scripts/validate/laplace.py` writes it (`surface_tension.csv`
/// beside this file, built into the binary): 2D drops at rest, centre pressure
/// against 1/R, gamma = the slope (docs/validation.md, the Laplace case). The
/// reference code's fit recorded in docs/model.md §24 was 3.0 at (T 0.4, h 2.5,
/// Lucy). 3D has no entry yet: a 3D scene with `[units]` must give
/// `units.model_surface_tension`.
const TABLE_CSV: &str = include_str!("surface_tension.csv");

const TABLE_HEADER: &str = "dimension,kernel,mass,noise_temperature,temperature,h,gamma";

/// The data lines of a built-in table file (`#` comments, then `header`,
/// then rows), each with its comma-separated fields trimmed.
pub fn table_lines<'a>(text: &'a str, header: &str) -> Result<Vec<(&'a str, Vec<&'a str>)>, String> {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
    match lines.next() {
        Some(h) if h.trim() == header => {}
        other => return Err(format!("header is {other:?}, not {header:?}")),
    }
    Ok(lines.map(|l| (l, l.split(',').map(str::trim).collect())).collect())
}

/// The rows of a table file: `#` comments, the header, then rows.
pub fn parse_surface_tension(text: &str) -> Result<Vec<SurfaceTension>, String> {
    let mut rows = Vec::new();
    for (line, f) in table_lines(text, TABLE_HEADER)? {
        let number = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok());
        let kernel = match f.first().and(f.get(1)).copied() {
            Some("lucy") => Some(KernelShape::Lucy),
            Some("wendland") => Some(KernelShape::Wendland),
            _ => None,
        };
        let row = (|| {
            Some(SurfaceTension {
                dimension: f.first()?.parse().ok()?,
                kernel: kernel?,
                mass: number(2)?,
                noise_temperature: number(3)?,
                temperature: number(4)?,
                h: number(5)?,
                gamma: number(6)?,
            })
        })();
        match row {
            Some(r) if f.len() == 7 && r.gamma > 0.0 => rows.push(r),
            _ => return Err(format!("row {line:?} is not {TABLE_HEADER:?} with gamma > 0")),
        }
    }
    if rows.is_empty() {
        return Err("no rows".into());
    }
    Ok(rows)
}

/// The built-in table (empty if the file were malformed; a test checks it is not).
pub fn surface_tension_table() -> &'static [SurfaceTension] {
    static TABLE: OnceLock<Vec<SurfaceTension>> = OnceLock::new();
    TABLE.get_or_init(|| parse_surface_tension(TABLE_CSV).unwrap_or_default())
}

/// The measured gamma of this model variant, if the table has it.
pub fn model_surface_tension(
    dimension: usize,
    kernel: KernelShape,
    mass: f64,
    noise_temperature: f64,
    temperature: f64,
    h: f64,
) -> Option<SurfaceTension> {
    let same = |a: f64, b: f64| (a - b).abs() < 1e-9;
    surface_tension_table().iter().copied().find(|e| {
        e.dimension == dimension
            && e.kernel == kernel
            && same(e.mass, mass)
            && same(e.noise_temperature, noise_temperature)
            && same(e.temperature, temperature)
            && same(e.h, h)
    })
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

#[cfg(test)]
mod table_tests {
    use super::*;

    #[test]
    fn the_built_in_surface_tension_table_parses() {
        let t = parse_surface_tension(TABLE_CSV).expect("surface_tension.csv parses");
        assert!(t
            .iter()
            .any(|e| e.kernel == KernelShape::Lucy && e.noise_temperature == 0.0));
        assert_eq!(surface_tension_table(), t.as_slice());
        let paper = model_surface_tension(2, KernelShape::Lucy, 1.0, 0.0, 0.4, 2.5).expect("the paper's row");
        assert!(paper.gamma > 0.0);
    }

    #[test]
    fn malformed_surface_tension_tables_are_refused() {
        let h = TABLE_HEADER;
        assert!(parse_surface_tension("a,b\n").is_err());
        assert!(parse_surface_tension(&format!("{h}\n")).is_err());
        assert!(parse_surface_tension(&format!("{h}\n2,lucy,1,0,0.4,2.5\n")).is_err());
        assert!(parse_surface_tension(&format!("{h}\n2,cubic,1,0,0.4,2.5,2.3\n")).is_err());
        assert!(parse_surface_tension(&format!("{h}\n2,lucy,1,0,0.4,2.5,-1\n")).is_err());
        assert!(parse_surface_tension(&format!("{h}\n2,lucy,1,0,0.4,2.5,2.3\n")).is_ok());
    }
}
