//! Bulk hexagonal order of a 2D cluster: |psi6| per particle over its first
//! neighbour shell, and the median over the bulk (docs/analysis.md).
//! A crystal has |psi6| near 1, a random arrangement about 0.35.

use super::grid::Grid;
use nalgebra::SVector;

/// The first-shell radius of a particle: midway between the first (a) and
/// second (sqrt 3 a) shells of a hexagonal lattice at its number density
/// rho/m, whose spacing is a = sqrt(2 m / (sqrt 3 rho)).
pub fn first_shell_radius(density: f64, mass: f64) -> f64 {
    let spacing = (2.0 * mass / (3f64.sqrt() * density)).sqrt();
    0.5 * (1.0 + 3f64.sqrt()) * spacing
}

/// |psi6| of every point from its neighbours within its first shell
/// (`shell[i]`, at most `max_shell`); NaN for a point with none.
pub fn psi6(points: &[SVector<f64, 2>], shell: &[f64], max_shell: f64) -> Vec<f64> {
    let grid = Grid::new(points, max_shell);
    (0..points.len())
        .map(|i| {
            let (mut re, mut im, mut n) = (0.0, 0.0, 0usize);
            grid.for_each_within(i, shell[i], |j, _| {
                let d = points[j] - points[i];
                let angle = 6.0 * d[1].atan2(d[0]);
                re += angle.cos();
                im += angle.sin();
                n += 1;
            });
            if n == 0 {
                f64::NAN
            } else {
                (re * re + im * im).sqrt() / n as f64
            }
        })
        .collect()
}

/// Bulk points: at least 90 % of the 90th percentile of the neighbour counts
/// within `h` (a surface particle has about half the bulk's count).
pub fn bulk<const D: usize>(points: &[SVector<f64, D>], h: f64) -> Vec<bool> {
    if points.is_empty() {
        return Vec::new();
    }
    let grid = Grid::new(points, h);
    let counts: Vec<usize> = (0..points.len()).map(|i| grid.count_within(i, h)).collect();
    let mut sorted = counts.clone();
    sorted.sort_unstable();
    let reference = sorted[((sorted.len() - 1) as f64 * 0.9).round() as usize] as f64;
    counts.iter().map(|&c| c as f64 >= 0.9 * reference).collect()
}

/// The median of the finite values, `None` when there is none.
pub fn median(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_unstable_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// The median |psi6| over the bulk points (over all when none is bulk).
pub fn bulk_median(psi: &[f64], is_bulk: &[bool]) -> Option<f64> {
    if is_bulk.iter().any(|&b| b) {
        median(psi.iter().zip(is_bulk).filter(|(_, &b)| b).map(|(&p, _)| p))
    } else {
        median(psi.iter().copied())
    }
}
