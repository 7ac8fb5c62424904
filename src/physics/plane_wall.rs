//! The plane wall (`wall.shape = "plane"`, docs/model.md, the wetting wall):
//! each row of the particle wall smeared into a uniform sheet of the same
//! areal density n (1/s per length in 2D, 1/s^2 per area in 3D). A particle
//! at distance d from a sheet feels the pair potential phi integrated over it,
//!   2D: U(d) = 2 n int_0^L phi(sqrt(x^2 + d^2)) dx,   L = sqrt(R^2 - d^2)
//!   3D: U(d) = 2 pi n int_d^R phi(r) r dr,
//! for phi the Hoover core (energy) and the wall attraction (energy per unit
//! mass of the particle, -2 a_w m_w W(r, H)). The force is -dU/dd along the
//! normal only: the wall has no corrugation, so no static friction.
//!
//! U and dU/dd are computed once by Gauss-Legendre quadrature on a grid of d
//! and interpolated by cubic Hermite splines; the force is the derivative of
//! the interpolated potential, so the pair (U, F) is exactly conservative.

use super::core::HooverCore;
use super::wall::Adhesion;

/// Intervals of the Hermite table over [0, R].
const TABLE_INTERVALS: usize = 2000;
/// Gauss-Legendre panels per quadrature (8 points each).
const PANELS: usize = 48;

/// 8-point Gauss-Legendre nodes and weights on [-1, 1].
const GL_NODES: [f64; 8] = [
    -0.960_289_856_497_536_3,
    -0.796_666_477_413_626_7,
    -0.525_532_409_916_329,
    -0.183_434_642_495_649_8,
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
const GL_WEIGHTS: [f64; 8] = [
    0.101_228_536_290_376_26,
    0.222_381_034_453_374_47,
    0.313_706_645_877_887_3,
    0.362_683_783_378_362,
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_47,
    0.101_228_536_290_376_26,
];

/// int_a^b f by composite Gauss-Legendre.
pub fn integrate(a: f64, b: f64, f: impl Fn(f64) -> f64) -> f64 {
    if b <= a {
        return 0.0;
    }
    let width = (b - a) / PANELS as f64;
    let mut sum = 0.0;
    for p in 0..PANELS {
        let mid = a + (p as f64 + 0.5) * width;
        for (x, w) in GL_NODES.iter().zip(GL_WEIGHTS) {
            sum += w * f(mid + 0.5 * width * x);
        }
    }
    0.5 * width * sum
}

/// A radial pair potential: phi(r) and phi'(r)/r, zero beyond `range`.
pub trait PairPotential {
    fn range(&self) -> f64;
    fn phi(&self, r: f64) -> f64;
    fn slope_over_r(&self, r: f64) -> f64;
}

impl PairPotential for HooverCore {
    fn range(&self) -> f64 {
        self.range
    }
    fn phi(&self, r: f64) -> f64 {
        self.potential(r * r)
    }
    fn slope_over_r(&self, r: f64) -> f64 {
        let s2 = self.range * self.range;
        if r * r >= s2 {
            return 0.0;
        }
        let t = 1.0 - r * r / s2;
        -self.strength * 2.0 / s2 * t * t * t
    }
}

/// The wall attraction per unit mass of the fluid particle, for one wall
/// particle of mass m_w.
pub struct AdhesionPotential<const D: usize> {
    pub adhesion: Adhesion<D>,
    pub m_w: f64,
}

impl<const D: usize> PairPotential for AdhesionPotential<D> {
    fn range(&self) -> f64 {
        self.adhesion.kernel.h
    }
    fn phi(&self, r: f64) -> f64 {
        self.adhesion.potential(1.0, self.m_w, r * r)
    }
    fn slope_over_r(&self, r: f64) -> f64 {
        if r >= self.adhesion.kernel.h {
            return 0.0;
        }
        -2.0 * self.adhesion.a_w * self.m_w * self.adhesion.kernel.dwdr_over_r_inside(r)
    }
}

/// U(d) and dU/dd of one sheet of areal density n, by quadrature.
pub fn sheet_potential(dimension: usize, n: f64, phi: &impl PairPotential, d: f64) -> (f64, f64) {
    let range = phi.range();
    let d = d.abs();
    if d >= range {
        return (0.0, 0.0);
    }
    if dimension == 2 {
        let l = (range * range - d * d).sqrt();
        let u = 2.0 * n * integrate(0.0, l, |x| phi.phi((x * x + d * d).sqrt()));
        let du = 2.0 * n * d * integrate(0.0, l, |x| phi.slope_over_r((x * x + d * d).sqrt()));
        (u, du)
    } else {
        let tau = std::f64::consts::TAU;
        let u = tau * n * integrate(d, range, |r| phi.phi(r) * r);
        (u, -tau * n * d * phi.phi(d))
    }
}

/// A cubic Hermite table of a sheet's U(d) for d in [0, range].
#[derive(Clone, Debug)]
pub struct SheetProfile {
    range: f64,
    step: f64,
    value: Vec<f64>,
    slope: Vec<f64>,
}

impl SheetProfile {
    pub fn new(dimension: usize, n: f64, phi: &impl PairPotential) -> Self {
        let range = phi.range();
        let step = range / TABLE_INTERVALS as f64;
        let (value, slope) = (0..=TABLE_INTERVALS)
            .map(|k| {
                if k == TABLE_INTERVALS {
                    (0.0, 0.0)
                } else {
                    sheet_potential(dimension, n, phi, k as f64 * step)
                }
            })
            .unzip();
        Self {
            range,
            step,
            value,
            slope,
        }
    }

    /// (U, dU/dd) at signed distance d (U is even in d).
    #[inline]
    pub fn at(&self, d: f64) -> (f64, f64) {
        let a = d.abs();
        if a >= self.range {
            return (0.0, 0.0);
        }
        let s = a / self.step;
        let k = (s as usize).min(TABLE_INTERVALS - 1);
        let t = s - k as f64;
        let (u0, u1) = (self.value[k], self.value[k + 1]);
        let (m0, m1) = (self.slope[k] * self.step, self.slope[k + 1] * self.step);
        let t2 = t * t;
        let t3 = t2 * t;
        let u =
            (2.0 * t3 - 3.0 * t2 + 1.0) * u0 + (t3 - 2.0 * t2 + t) * m0 + (-2.0 * t3 + 3.0 * t2) * u1 + (t3 - t2) * m1;
        let du = ((6.0 * t2 - 6.0 * t) * u0
            + (3.0 * t2 - 4.0 * t + 1.0) * m0
            + (6.0 * t - 6.0 * t2) * u1
            + (3.0 * t2 - 2.0 * t) * m1)
            / self.step;
        (u, if d < 0.0 { -du } else { du })
    }
}

/// The sheets of a plane wall and their tabulated potentials.
#[derive(Clone, Debug)]
pub struct PlaneWall {
    /// Heights of the sheets (the rows of the particle wall).
    pub sheets: Vec<f64>,
    core: SheetProfile,
    adhesion: Option<SheetProfile>,
}

impl PlaneWall {
    /// The plane form of a particle wall with rows at `sheets`, `spacing`
    /// along a row and wall particles of mass m_w.
    pub fn new<const D: usize>(
        sheets: Vec<f64>,
        spacing: f64,
        m_w: f64,
        core: HooverCore,
        adhesion: Option<Adhesion<D>>,
    ) -> Self {
        let n = 1.0 / spacing.powi(D as i32 - 1);
        Self {
            sheets,
            core: SheetProfile::new(D, n, &core),
            adhesion: adhesion.map(|adhesion| SheetProfile::new(D, n, &AdhesionPotential { adhesion, m_w })),
        }
    }

    /// (potential energy, acceleration along y) of a fluid particle of mass m at height y.
    #[inline]
    pub fn at(&self, y: f64, m: f64) -> (f64, f64) {
        let (mut energy, mut force) = (0.0, 0.0);
        let (mut energy_per_mass, mut acceleration) = (0.0, 0.0);
        for &sheet in &self.sheets {
            let d = y - sheet;
            let (u, du) = self.core.at(d);
            energy += u;
            force -= du;
            if let Some(a) = &self.adhesion {
                let (u, du) = a.at(d);
                energy_per_mass += u;
                acceleration -= du;
            }
        }
        (energy + m * energy_per_mass, force / m + acceleration)
    }

    /// The summed core potential's largest value along the normal: the
    /// plane wall's barrier (the same on every path).
    pub fn barrier(&self) -> f64 {
        let top = self.sheets.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let bottom = self.sheets.iter().copied().fold(f64::INFINITY, f64::min);
        let (lo, hi) = (bottom - self.core.range, top + self.core.range);
        let steps = ((hi - lo) / 0.005).ceil() as usize;
        (0..=steps)
            .map(|k| {
                let y = lo + (hi - lo) * k as f64 / steps as f64;
                self.sheets.iter().map(|&s| self.core.at(y - s).0).sum::<f64>()
            })
            .fold(0.0, f64::max)
    }
}
