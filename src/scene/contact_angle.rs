//! The contact-angle calibration (docs/model.md, the wetting wall): the
//! static angle of sessile drops (gravity off) against the wall attraction
//! a_w/a, measured by `scripts/validate.sh wetting` and written by
//! `scripts/validate/wetting.py` into `contact_angle.csv` beside this file,
//! which is built into the binary. `wall.contact_angle` resolves a_w by
//! interpolating this table for the scene's model variant and wall.

use super::schema::{Scene, WallShape};
use super::SceneError;
use crate::kernel::KernelShape;
use std::sync::OnceLock;

const TABLE_CSV: &str = include_str!("contact_angle.csv");

const TABLE_HEADER: &str =
    "dimension,shape,kernel,mass,noise_temperature,temperature,h,strength,range,spacing,rows,diameter,a_w_over_a,angle";

/// One calibration point: a model variant and wall, a drop size, a_w/a and
/// the measured angle (degrees).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrationPoint {
    pub variant: Variant,
    pub diameter: f64,
    pub a_w_over_a: f64,
    pub angle: f64,
}

/// What the angle depends on besides a_w: the liquid's model and the wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Variant {
    pub dimension: usize,
    pub shape: WallShape,
    pub kernel: KernelShape,
    pub mass: f64,
    /// k T_n of `[pair_noise]`, 0 without it.
    pub noise_temperature: f64,
    pub temperature: f64,
    pub h: f64,
    pub strength: f64,
    pub range: f64,
    pub spacing: f64,
    pub rows: usize,
}

impl Variant {
    /// The variant of a scene with a wall.
    pub fn of(scene: &Scene) -> Option<Self> {
        let w = scene.wall.as_ref()?;
        let m = &scene.material;
        Some(Self {
            dimension: scene.dimension,
            shape: w.shape,
            kernel: m.kernel,
            mass: m.mass,
            noise_temperature: scene.pair_noise.as_ref().map_or(0.0, |n| n.temperature),
            temperature: scene
                .thermostat
                .as_ref()
                .and_then(|t| t.temperature)
                .unwrap_or(m.temperature),
            h: m.h,
            strength: w.strength,
            range: w.range,
            spacing: w.spacing,
            rows: w.rows,
        })
    }

    fn same(&self, o: &Self) -> bool {
        let eq = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(1.0);
        self.dimension == o.dimension
            && self.shape == o.shape
            && self.kernel == o.kernel
            && self.rows == o.rows
            && eq(self.mass, o.mass)
            && eq(self.noise_temperature, o.noise_temperature)
            && eq(self.temperature, o.temperature)
            && eq(self.h, o.h)
            && eq(self.strength, o.strength)
            && eq(self.range, o.range)
            && eq(self.spacing, o.spacing)
    }

    pub fn describe(&self) -> String {
        format!(
            "d {}, {} wall (c_r {}, range {}, spacing {}, {} rows), {} kernel, m {}, k T_n {}, T {}, h {}",
            self.dimension,
            self.shape.name(),
            self.strength,
            self.range,
            self.spacing,
            self.rows,
            self.kernel.name(),
            self.mass,
            self.noise_temperature,
            self.temperature,
            self.h
        )
    }
}

/// The rows of a table file: `#` comments, the header, then rows.
pub fn parse_calibration(text: &str) -> Result<Vec<CalibrationPoint>, String> {
    let mut rows = Vec::new();
    for (line, f) in super::units::table_lines(text, TABLE_HEADER)? {
        let number = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok()).filter(|v| v.is_finite());
        let row = (|| {
            let shape = match *f.get(1)? {
                "particles" => WallShape::Particles,
                "plane" => WallShape::Plane,
                _ => return None,
            };
            let kernel = match *f.get(2)? {
                "lucy" => KernelShape::Lucy,
                "wendland" => KernelShape::Wendland,
                _ => return None,
            };
            Some(CalibrationPoint {
                variant: Variant {
                    dimension: f.first()?.parse().ok()?,
                    shape,
                    kernel,
                    mass: number(3)?,
                    noise_temperature: number(4)?,
                    temperature: number(5)?,
                    h: number(6)?,
                    strength: number(7)?,
                    range: number(8)?,
                    spacing: number(9)?,
                    rows: f.get(10)?.parse().ok()?,
                },
                diameter: number(11)?,
                a_w_over_a: number(12)?,
                angle: number(13)?,
            })
        })();
        match row {
            Some(r) if f.len() == 14 && (0.0..=180.0).contains(&r.angle) && r.a_w_over_a >= 0.0 => rows.push(r),
            _ => {
                return Err(format!(
                    "row {line:?} is not {TABLE_HEADER:?} with 0 <= angle <= 180, a_w_over_a >= 0"
                ))
            }
        }
    }
    Ok(rows)
}

/// The built-in table (empty if the file were malformed; a test checks it is not).
pub fn calibration_table() -> &'static [CalibrationPoint] {
    static TABLE: OnceLock<Vec<CalibrationPoint>> = OnceLock::new();
    TABLE.get_or_init(|| parse_calibration(TABLE_CSV).unwrap_or_default())
}

/// An angle resolved into a_w: the value and where it came from, for the log.
#[derive(Clone, Debug, PartialEq)]
pub struct Resolved {
    pub a_w_over_a: f64,
    /// The calibration drop size used: the nearest to the scene's drop whose
    /// calibrated angles cover the asked one.
    pub diameter: f64,
    /// The bracketing points (a_w/a, angle).
    pub between: [AnglePoint; 2],
}

/// A calibration point as (a_w/a, angle in degrees).
pub type AnglePoint = (f64, f64);

/// a_w/a for `angle` from the points of one variant and size, by linear
/// interpolation of cos(angle) in a_w between the bracketing points (the
/// mean-field relation is linear in cos). Err: the calibrated range.
pub fn interpolate(points: &[AnglePoint], angle: f64) -> Result<(f64, [AnglePoint; 2]), (f64, f64)> {
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let lo = sorted.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let hi = sorted.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let c = angle.to_radians().cos();
    for pair in sorted.windows(2) {
        let (c0, c1) = (pair[0].1.to_radians().cos(), pair[1].1.to_radians().cos());
        if c0 != c1 && (c - c0) * (c - c1) <= 0.0 {
            let t = (c - c0) / (c1 - c0);
            return Ok((pair[0].0 + t * (pair[1].0 - pair[0].0), [pair[0], pair[1]]));
        }
    }
    Err((lo, hi))
}

/// Resolve `wall.contact_angle` of the scene into a_w/a from the table.
pub fn resolve(scene: &Scene, angle: f64, table: &[CalibrationPoint]) -> Result<Resolved, SceneError> {
    let variant = Variant::of(scene).expect("called with a wall");
    let rows: Vec<&CalibrationPoint> = table.iter().filter(|p| p.variant.same(&variant)).collect();
    if rows.is_empty() {
        let mut known: Vec<String> = table.iter().map(|p| p.variant.describe()).collect();
        known.dedup();
        return Err(SceneError::new(
            "wall.contact_angle",
            &format!(
                "no contact-angle calibration for this model and wall ({})",
                variant.describe()
            ),
            &format!(
                "wall.a_w instead, or a calibrated variant: {} (scripts/validate.sh wetting adds rows)",
                known.join("; ")
            ),
        ));
    }
    // The calibrated sizes nearest the scene's first drop first (in log D);
    // the first whose table covers the angle is used.
    let size = scene.drops.first().and_then(|d| d.diameter).unwrap_or(f64::NAN);
    let mut sizes: Vec<f64> = rows.iter().map(|p| p.diameter).collect();
    sizes.sort_by(f64::total_cmp);
    sizes.dedup();
    if size.is_finite() {
        sizes.sort_by(|a, b| (a / size).ln().abs().total_cmp(&(b / size).ln().abs()));
    } else {
        sizes.reverse();
    }
    let mut ranges = Vec::new();
    for &diameter in &sizes {
        let points: Vec<AnglePoint> = rows
            .iter()
            .filter(|p| p.diameter == diameter)
            .map(|p| (p.a_w_over_a, p.angle))
            .collect();
        match interpolate(&points, angle) {
            Ok((a_w_over_a, between)) => {
                return Ok(Resolved {
                    a_w_over_a,
                    diameter,
                    between,
                })
            }
            Err((lo, hi)) => ranges.push(format!("{lo:.1}-{hi:.1} deg at D {diameter}")),
        }
    }
    Err(SceneError::new(
        "wall.contact_angle",
        &format!(
            "{angle} deg is outside the calibrated range of this model and wall ({})",
            ranges.join("; ")
        ),
        "an angle within a calibrated range, or wall.a_w directly",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_table_parses() {
        let t = parse_calibration(TABLE_CSV).expect("contact_angle.csv parses");
        assert!(!t.is_empty());
        assert_eq!(calibration_table(), t.as_slice());
    }

    #[test]
    fn interpolation_is_linear_in_the_cosine_and_refuses_outside() {
        let points = [(0.0, 180.0), (0.5, 90.0), (1.0, 0.0)];
        let (a, between) = interpolate(&points, 90.0).unwrap();
        assert!((a - 0.5).abs() < 1e-12, "{a}");
        assert!(between.contains(&(0.5, 90.0)));
        // cos 120 = -0.5: a quarter of the way from 180 (cos -1) to 90 (cos 0) in cos is half way.
        let (a, _) = interpolate(&points, 120.0).unwrap();
        assert!((a - 0.25).abs() < 1e-12, "{a}");
        let narrow = [(0.2, 150.0), (0.4, 100.0)];
        assert_eq!(interpolate(&narrow, 170.0), Err((100.0, 150.0)));
        assert_eq!(interpolate(&narrow, 60.0), Err((100.0, 150.0)));
    }

    #[test]
    fn malformed_tables_are_refused() {
        let h = TABLE_HEADER;
        assert!(parse_calibration("a,b\n").is_err());
        assert!(parse_calibration(&format!("{h}\n2,plane,lucy,1,0,0.4,2.5,30,1,0.4,2,39.6,0.3\n")).is_err());
        assert!(parse_calibration(&format!("{h}\n2,round,lucy,1,0,0.4,2.5,30,1,0.4,2,39.6,0.3,100\n")).is_err());
        assert!(parse_calibration(&format!("{h}\n2,plane,lucy,1,0,0.4,2.5,30,1,0.4,2,39.6,0.3,200\n")).is_err());
        assert!(parse_calibration(&format!("{h}\n2,plane,lucy,1,0,0.4,2.5,30,1,0.4,2,39.6,0.3,100\n")).is_ok());
    }
}
