//! Spread, contact-line width and the thinnest film of a drop over a wall
//! (docs/analysis.md). x (and z) are lateral, y the wall normal.

use nalgebra::SVector;

/// The lateral extent: along x in 2D, the larger of the extents along x and
/// z in 3D. 0 for no points.
pub fn lateral_extent<'a, const D: usize>(points: impl IntoIterator<Item = &'a SVector<f64, D>>) -> f64 {
    let axes: &[usize] = if D == 3 { &[0, 2] } else { &[0] };
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for x in points {
        for (k, &axis) in axes.iter().enumerate() {
            lo[k] = lo[k].min(x[axis]);
            hi[k] = hi[k].max(x[axis]);
        }
    }
    (0..axes.len())
        .map(|k| hi[k] - lo[k])
        .filter(|e| e.is_finite())
        .fold(0.0, f64::max)
}

/// The thinnest film of a drop on the wall: its particles' volumes m/rho
/// summed in columns of width `bin` along x (2D), or in rings of width `bin`
/// about the vertical axis through `axis` (3D), over the column's width (or
/// ring's area): the liquid's local thickness, whether or not it lies on the
/// wall (a neck lifted off the wall counts as thin). The thickest column on
/// each side of `axis` (2D) or the thickest ring (3D) is the rim; the result
/// is the smallest thickness from rim to rim (2D) or from the axis to the
/// rim (3D), an empty column counting 0.
pub fn thinnest_film<const D: usize>(
    points: &[SVector<f64, D>],
    volume: &[f64],
    bin: f64,
    axis: &SVector<f64, D>,
) -> Option<f64> {
    if points.is_empty() {
        return None;
    }
    let lateral = |x: &SVector<f64, D>| -> f64 {
        if D == 3 {
            ((x[0] - axis[0]).powi(2) + (x[2] - axis[2]).powi(2)).sqrt()
        } else {
            x[0] - axis[0]
        }
    };
    let lo = points.iter().map(lateral).fold(f64::INFINITY, f64::min);
    let hi = points.iter().map(lateral).fold(f64::NEG_INFINITY, f64::max);
    let first = if D == 3 { 0.0 } else { lo };
    let columns = ((hi - first) / bin).floor() as usize + 1;
    let mut thickness = vec![0.0f64; columns];
    for (x, v) in points.iter().zip(volume) {
        let k = (((lateral(x) - first) / bin).floor() as usize).min(columns - 1);
        thickness[k] += v;
    }
    for (k, t) in thickness.iter_mut().enumerate() {
        // Column width (2D) or ring area (3D).
        *t /= if D == 3 {
            std::f64::consts::PI * (((k + 1) * (k + 1) - k * k) as f64) * bin * bin
        } else {
            bin
        };
    }
    // The column holding the axis splits the two sides in 2D.
    let centre = if D == 3 {
        0
    } else {
        (((0.0 - first) / bin).floor().max(0.0) as usize).min(columns - 1)
    };
    let argmax = |range: std::ops::Range<usize>| {
        range.clone().fold(
            range.start,
            |best, k| if thickness[k] > thickness[best] { k } else { best },
        )
    };
    let (left, right) = if D == 3 {
        (0, argmax(0..columns))
    } else {
        (argmax(0..centre + 1), argmax(centre..columns))
    };
    thickness[left..=right].iter().copied().reduce(f64::min)
}
