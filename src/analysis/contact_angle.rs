//! The contact angle of a drop on a wall (docs/analysis.md): a least-squares
//! circle (2D) or sphere (3D) through the drop's surface particles above its
//! lowest rows, and the angle through the liquid where it meets the contact
//! line.

use nalgebra::{DMatrix, DVector, SVector};

/// Surface particles fitted only when higher than this above the lowest
/// particle: the few rows the wall's core flattens do not enter.
pub const LIFT: f64 = 3.0;
/// Angular bins for the surface particles: 120 in 2D; 24 (cosine of the
/// polar angle) x 48 (azimuth) in 3D.
const BINS_2D: usize = 120;
const POLAR_BINS_3D: usize = 24;
const AZIMUTH_BINS_3D: usize = 48;

#[derive(Clone, Debug, PartialEq)]
pub struct CapFit<const D: usize> {
    /// Degrees, through the liquid: 90 when the centre is on the contact
    /// line, 180 for a circle that only touches it.
    pub angle_deg: f64,
    pub centre: SVector<f64, D>,
    pub radius: f64,
    /// Height of the contact line (the lowest particle).
    pub contact_line: f64,
    /// The surface points the fit used.
    pub surface: Vec<SVector<f64, D>>,
}

/// The surface points: about the centroid, in each angular bin the point
/// farthest from it.
pub fn surface<const D: usize>(points: &[SVector<f64, D>]) -> Vec<SVector<f64, D>> {
    if points.is_empty() {
        return Vec::new();
    }
    let centroid = points.iter().sum::<SVector<f64, D>>() / points.len() as f64;
    let bins = if D == 2 {
        BINS_2D
    } else {
        POLAR_BINS_3D * AZIMUTH_BINS_3D
    };
    let mut best: Vec<Option<(f64, usize)>> = vec![None; bins];
    for (i, x) in points.iter().enumerate() {
        let d = x - centroid;
        let r = d.norm();
        if r == 0.0 {
            continue;
        }
        let wrap = |angle: f64, n: usize| {
            (((angle + std::f64::consts::PI) / std::f64::consts::TAU * n as f64) as usize).min(n - 1)
        };
        let bin = if D == 2 {
            wrap(d[1].atan2(d[0]), BINS_2D)
        } else {
            // The polar axis is y, the wall normal.
            let polar = (((d[1] / r + 1.0) * 0.5 * POLAR_BINS_3D as f64) as usize).min(POLAR_BINS_3D - 1);
            polar * AZIMUTH_BINS_3D + wrap(d[2].atan2(d[0]), AZIMUTH_BINS_3D)
        };
        if best[bin].is_none_or(|(rb, _)| r > rb) {
            best[bin] = Some((r, i));
        }
    }
    best.into_iter().flatten().map(|(_, i)| points[i]).collect()
}

/// Algebraic (Kasa) least-squares circle or sphere: |x|^2 + c.x + f = 0,
/// linear in (c, f). `None` for fewer than D + 2 points or a singular fit.
pub fn fit_sphere<const D: usize>(points: &[SVector<f64, D>]) -> Option<(SVector<f64, D>, f64)> {
    if points.len() < D + 2 {
        return None;
    }
    let a = DMatrix::from_fn(points.len(), D + 1, |r, c| if c < D { points[r][c] } else { 1.0 });
    let rhs = DVector::from_fn(points.len(), |r, _| -points[r].norm_squared());
    let solution = a.svd(true, true).solve(&rhs, 1e-12).ok()?;
    let centre = SVector::<f64, D>::from_fn(|k, _| -0.5 * solution[k]);
    let r2 = centre.norm_squared() - solution[D];
    (r2 > 0.0 && r2.is_finite()).then(|| (centre, r2.sqrt()))
}

/// The contact angle of a drop whose lowest particle is on the contact line.
pub fn contact_angle<const D: usize>(points: &[SVector<f64, D>]) -> Option<CapFit<D>> {
    let contact_line = points.iter().map(|x| x[1]).fold(f64::INFINITY, f64::min);
    let surface: Vec<_> = surface(points)
        .into_iter()
        .filter(|x| x[1] > contact_line + LIFT)
        .collect();
    let (centre, radius) = fit_sphere(&surface)?;
    let cosine = (-(centre[1] - contact_line) / radius).clamp(-1.0, 1.0);
    Some(CapFit {
        angle_deg: cosine.acos().to_degrees(),
        centre,
        radius,
        contact_line,
        surface,
    })
}

/// 2D: the angles at the left and right ends of the contact line (degrees,
/// through the liquid), each from a circle fitted to the surface points on
/// its side of the apex (the highest surface point) only, above the same LIFT. On an inclined
/// wall (gravity tilted towards +x) the right one is the advancing angle and
/// the left one the receding angle. `None` in 3D or when a fit fails.
pub fn side_angles<const D: usize>(points: &[SVector<f64, D>]) -> Option<[f64; 2]> {
    if D != 2 || points.is_empty() {
        return None;
    }
    let contact_line = points.iter().map(|x| x[1]).fold(f64::INFINITY, f64::min);
    let surface: Vec<_> = surface(points)
        .into_iter()
        .filter(|x| x[1] > contact_line + LIFT)
        .collect();
    // The apex splits the cap into its two sides: on a tilted or sliding drop
    // it stays between the contact lines where the centroid need not.
    let apex_x = surface.iter().max_by(|a, b| a[1].total_cmp(&b[1]))?[0];
    let angle_of = |left: bool| {
        let side: Vec<SVector<f64, D>> = surface.iter().filter(|x| (x[0] < apex_x) == left).copied().collect();
        let (centre, radius) = fit_sphere(&side)?;
        let cosine = (-(centre[1] - contact_line) / radius).clamp(-1.0, 1.0);
        Some(cosine.acos().to_degrees())
    };
    Some([angle_of(true)?, angle_of(false)?])
}
