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

/// The columns (2D) or rings (3D) of width `bin` in which the thinnest film
/// is measured: along x from the leftmost point (2D), or about the vertical
/// axis through `axis` (3D). Shared by the analysis (one process, the main
/// drop) and the run's diagnostics (every rank bins its own particles).
#[derive(Clone, Debug)]
pub struct FilmColumns<const D: usize> {
    pub axis: SVector<f64, D>,
    pub first: f64,
    pub bin: f64,
    pub count: usize,
}

impl<const D: usize> FilmColumns<D> {
    /// Columns covering lateral positions `lo..=hi` (as `lateral` gives them).
    pub fn new(axis: SVector<f64, D>, lo: f64, hi: f64, bin: f64) -> Self {
        let first = if D == 3 { 0.0 } else { lo };
        let count = ((hi - first) / bin).floor().max(0.0) as usize + 1;
        Self {
            axis,
            first,
            bin,
            count,
        }
    }

    /// The lateral coordinate: x - axis x (2D), the distance from the axis (3D).
    pub fn lateral(&self, x: &SVector<f64, D>) -> f64 {
        if D == 3 {
            ((x[0] - self.axis[0]).powi(2) + (x[2] - self.axis[2]).powi(2)).sqrt()
        } else {
            x[0] - self.axis[0]
        }
    }

    /// The column of a point (clamped to the range).
    pub fn index(&self, x: &SVector<f64, D>) -> usize {
        let k = ((self.lateral(x) - self.first) / self.bin).floor();
        (k.max(0.0) as usize).min(self.count - 1)
    }

    /// Column width (2D) or ring area (3D): volume over it is a thickness.
    fn footprint(&self, k: usize) -> f64 {
        if D == 3 {
            std::f64::consts::PI * (((k + 1) * (k + 1) - k * k) as f64) * self.bin * self.bin
        } else {
            self.bin
        }
    }

    /// The thinnest film from the volume in each column: the thickest column
    /// on each side of the axis (2D) or the thickest ring (3D) is the rim; the
    /// result is the smallest thickness from rim to rim (2D) or from the axis
    /// to the rim (3D), an empty column counting 0.
    pub fn thinnest(&self, volume: &[f64]) -> Option<f64> {
        if volume.len() != self.count || self.count == 0 {
            return None;
        }
        let thickness: Vec<f64> = volume.iter().enumerate().map(|(k, v)| v / self.footprint(k)).collect();
        // The column holding the axis splits the two sides in 2D.
        let centre = if D == 3 {
            0
        } else {
            (((0.0 - self.first) / self.bin).floor().max(0.0) as usize).min(self.count - 1)
        };
        let argmax = |range: std::ops::Range<usize>| {
            range.clone().fold(
                range.start,
                |best, k| if thickness[k] > thickness[best] { k } else { best },
            )
        };
        let (left, right) = if D == 3 {
            (0, argmax(0..self.count))
        } else {
            (argmax(0..centre + 1), argmax(centre..self.count))
        };
        thickness[left..=right].iter().copied().reduce(f64::min)
    }
}

/// The thinnest film of a drop on the wall: its particles' volumes m/rho
/// summed in columns of width `bin` along x (2D), or in rings of width `bin`
/// about the vertical axis through `axis` (3D), over the column's width (or
/// ring's area): the liquid's local thickness, whether or not it lies on the
/// wall (a neck lifted off the wall counts as thin). See
/// `FilmColumns::thinnest` for the rim-to-rim rule.
pub fn thinnest_film<const D: usize>(
    points: &[SVector<f64, D>],
    volume: &[f64],
    bin: f64,
    axis: &SVector<f64, D>,
) -> Option<f64> {
    if points.is_empty() {
        return None;
    }
    let probe = FilmColumns::new(*axis, 0.0, 0.0, bin);
    let lo = points.iter().map(|x| probe.lateral(x)).fold(f64::INFINITY, f64::min);
    let hi = points
        .iter()
        .map(|x| probe.lateral(x))
        .fold(f64::NEG_INFINITY, f64::max);
    let columns = FilmColumns::new(*axis, lo, hi, bin);
    let mut per_column = vec![0.0f64; columns.count];
    for (x, v) in points.iter().zip(volume) {
        per_column[columns.index(x)] += v;
    }
    columns.thinnest(&per_column)
}
