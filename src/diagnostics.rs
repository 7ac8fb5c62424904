//! Global diagnostics: energies, spread diameter, apex height, thinnest
//! film, densest particle, centre of mass and the four-fold shape mode of a
//! 2D drop.

use crate::analysis::film::FilmColumns;
use crate::domain::Domain;
use crate::exact_sum::ExactSum;
use crate::neighbors::NeighborList;
use crate::particles::{Kind, Particles};
use crate::physics::Physics;
use nalgebra::SVector;

/// A fluid particle with fewer fluid neighbours inside h than this is
/// "ejected" and left out of spread and apex (a particle on a drop's surface
/// has about 15 at h = 2.5, a lone one none).
pub const ATTACHED_NEIGHBOURS: usize = 5;

#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostics {
    pub kinetic_energy: f64,
    /// sum m u, which holds the attractive vdW energy -a rho* (caloric EOS).
    pub internal_energy: f64,
    /// Core potentials (wall and anti-clumping) plus gravity m g y.
    pub potential_energy: f64,
    pub total_energy: f64,
    /// Horizontal extent, max x - min x, of the attached fluid particles
    /// (those with at least ATTACHED_NEIGHBOURS fluid neighbours inside h), so
    /// that single ejected particles do not count as spread.
    pub spread_diameter: f64,
    /// Highest attached fluid y above the wall surface (above y = 0 without a wall).
    pub apex_height: f64,
    /// Lowest attached fluid y above the wall surface: the drop has lifted
    /// off when this exceeds the wall's core range.
    pub bottom_height: f64,
    /// The thinnest film of the attached fluid on the wall (length, not over
    /// H): `FilmColumns::thinnest` of their volumes m/rho in columns of h/2,
    /// as `dropmpi analyse` measures it for the main drop. None without a wall
    /// or while no attached particle is within the wall's core range.
    pub thinnest_film: Option<f64>,
    pub max_density: f64,
    pub n_fluid: u64,
    pub center_of_mass: Vec<f64>,
    /// Total momentum sum m v of the fluid, excluded particles included (they
    /// keep the velocity they left the box with): conserved without external
    /// forces (no wall, no gravity); the stress tests assert it.
    pub momentum: Vec<f64>,
    /// Particles excluded from the run (`domain.escape = "exclude"`).
    pub n_excluded: u64,
    /// Kinetic plus internal energy the excluded particles carried out of the
    /// box: total_energy + excluded_energy is the energy-mode budget.
    pub excluded_energy: f64,
}

/// Measure the owned particles and reduce over all ranks. `wall_top` is the
/// wall surface height.
pub fn measure<const D: usize>(
    domain: &Domain,
    p: &Particles<D>,
    physics: &Physics<D>,
    nl: &NeighborList,
    wall_top: Option<f64>,
) -> Diagnostics {
    // Exact sums: the same bits whatever the order of particles or ranks.
    let mut kinetic = ExactSum::new();
    let mut internal = ExactSum::new();
    let mut potential = ExactSum::new();
    let mut mass = ExactSum::new();
    let mut moment = vec![ExactSum::new(); D];
    let mut momentum = vec![ExactSum::new(); D];
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi, mut rho_hi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    let mut n_fluid = 0u64;
    let mut n_excluded = 0u64;
    let mut attached = Vec::new();
    let mut excluded_energy = ExactSum::new();
    for i in (0..p.n_owned).filter(|&i| p.kind[i] == Kind::Excluded) {
        let m = p.mass[i];
        excluded_energy.add(0.5 * m * p.velocity[i].norm_squared());
        excluded_energy.add(m * p.internal_energy[i]);
        for (sum, v) in momentum.iter_mut().zip(p.velocity[i].iter()) {
            sum.add(m * v);
        }
        n_excluded += 1;
    }
    for i in (0..p.n_owned).filter(|&i| p.kind[i] == Kind::Fluid) {
        let m = p.mass[i];
        let x = p.position[i];
        kinetic.add(0.5 * m * p.velocity[i].norm_squared());
        internal.add(m * p.internal_energy[i]);
        if let Some(g) = &physics.gravity {
            potential.add(g.potential(m, &x));
        }
        if let Some(ac) = &physics.anti_clumping {
            for &j in nl.short(i) {
                // Each fluid pair once: half from each side.
                potential.add(0.5 * ac.core.potential((x - p.position[j as usize]).norm_squared()));
            }
        }
        if let Some(w) = &physics.wall {
            match &w.plane {
                Some(plane) => potential.add(plane.at(x[1], m).0),
                None => {
                    for &j in nl.walls(i) {
                        let j = j as usize;
                        let r2 = (x - p.position[j]).norm_squared();
                        potential.add(w.core.potential(r2));
                        if let Some(a) = &w.adhesion {
                            potential.add(a.potential(m, p.mass[j], r2));
                        }
                    }
                }
            }
        }
        mass.add(m);
        for d in 0..D {
            moment[d].add(m * x[d]);
            momentum[d].add(m * p.velocity[i][d]);
        }
        let h2 = physics.short.h * physics.short.h;
        let within_h = nl
            .short(i)
            .iter()
            .filter(|&&j| (x - p.position[j as usize]).norm_squared() < h2)
            .count();
        if within_h >= ATTACHED_NEIGHBOURS {
            x_lo = x_lo.min(x[0]);
            x_hi = x_hi.max(x[0]);
            y_lo = y_lo.min(x[1]);
            y_hi = y_hi.max(x[1]);
            attached.push(i);
        }
        rho_hi = rho_hi.max(p.density[i]);
        n_fluid += 1;
    }
    let kinetic = domain.global_exact_sum(&kinetic);
    let internal = domain.global_exact_sum(&internal);
    let potential = domain.global_exact_sum(&potential);
    let mass = domain.global_exact_sum(&mass);
    let center_of_mass: Vec<f64> = moment.iter().map(|m| domain.global_exact_sum(m) / mass).collect();
    let momentum = momentum.iter().map(|m| domain.global_exact_sum(m)).collect();
    let x_lo = domain.global_min(x_lo);
    let x_hi = domain.global_max(x_hi);
    let y_lo = domain.global_min(y_lo);
    let y_hi = domain.global_max(y_hi);
    let touching = match (&physics.wall, wall_top) {
        (Some(w), Some(top)) => y_lo - top < w.core.range,
        _ => false,
    };
    let thinnest_film = if touching {
        let mut axis = SVector::<f64, D>::zeros();
        axis.iter_mut().zip(&center_of_mass).for_each(|(a, c)| *a = *c);
        thinnest_film_of(domain, p, &attached, axis, (x_lo, x_hi), 0.5 * physics.short.h)
    } else {
        None
    };
    Diagnostics {
        kinetic_energy: kinetic,
        internal_energy: internal,
        potential_energy: potential,
        total_energy: kinetic + internal + potential,
        spread_diameter: x_hi - x_lo,
        apex_height: y_hi - wall_top.unwrap_or(0.0),
        bottom_height: y_lo - wall_top.unwrap_or(0.0),
        thinnest_film,
        max_density: domain.global_max(rho_hi),
        n_fluid: domain.global_sum_u64(n_fluid),
        center_of_mass,
        momentum,
        n_excluded: domain.global_sum_u64(n_excluded),
        excluded_energy: domain.global_exact_sum(&excluded_energy),
    }
}

/// Volumes are summed as integers of 2^-32 so that the columns, and so the
/// film, have the same bits on any rank count.
const FILM_VOLUME_QUANTUM: f64 = 4294967296.0;
/// More columns than this (a spread of 10^6 h/2) is not a film: no value.
const FILM_MAX_COLUMNS: usize = 1 << 20;

/// The thinnest film of the `attached` owned particles over all ranks
/// (collective): columns along x between the global `x_range` (2D), rings out
/// to the farthest attached particle from the vertical axis through `axis`
/// (3D), each rank binning its own particles.
fn thinnest_film_of<const D: usize>(
    domain: &Domain,
    p: &Particles<D>,
    attached: &[usize],
    axis: SVector<f64, D>,
    x_range: (f64, f64),
    bin: f64,
) -> Option<f64> {
    let probe = FilmColumns::new(axis, 0.0, 0.0, bin);
    let (lo, hi) = if D == 3 {
        let far = attached
            .iter()
            .map(|&i| probe.lateral(&p.position[i]))
            .fold(0.0, f64::max);
        (0.0, domain.global_max(far))
    } else {
        (x_range.0 - axis[0], x_range.1 - axis[0])
    };
    if !(hi >= lo) || (hi - lo) / bin >= FILM_MAX_COLUMNS as f64 {
        return None;
    }
    let columns = FilmColumns::new(axis, lo, hi, bin);
    let mut local = vec![0u64; columns.count];
    for &i in attached {
        local[columns.index(&p.position[i])] += (p.mass[i] / p.density[i] * FILM_VOLUME_QUANTUM).round() as u64;
    }
    let volume: Vec<f64> = domain
        .global_sum_u64_vec(&local)
        .iter()
        .map(|&q| q as f64 / FILM_VOLUME_QUANTUM)
        .collect();
    columns.thinnest(&volume)
}

/// Four-fold shape mode m4 = |sum r^4 e^{4 i theta}| / sum r^4 about the
/// centroid of 2D points (a square block: 0.43; a round drop: < 0.05).
/// Exact sums, so the value does not depend on the order of the points.
pub fn fourfold_mode(points: &[[f64; 2]]) -> f64 {
    fourfold_mode_in(&Domain::serial(), points)
}

/// `fourfold_mode` of the points of every rank together.
pub fn fourfold_mode_in(domain: &Domain, points: &[[f64; 2]]) -> f64 {
    let n = domain.global_sum_u64(points.len() as u64).max(1) as f64;
    let sum = |f: &dyn Fn(&[f64; 2]) -> f64| {
        let mut s = ExactSum::new();
        points.iter().for_each(|p| s.add(f(p)));
        domain.global_exact_sum(&s)
    };
    let cx = sum(&|p| p[0]) / n;
    let cy = sum(&|p| p[1]) / n;
    let weight = |p: &[f64; 2]| {
        let (x, y) = (p[0] - cx, p[1] - cy);
        let r2 = x * x + y * y;
        (r2 * r2, 4.0 * y.atan2(x))
    };
    let re = sum(&|p| {
        let (w, a) = weight(p);
        w * a.cos()
    });
    let im = sum(&|p| {
        let (w, a) = weight(p);
        w * a.sin()
    });
    let norm = sum(&|p| weight(p).0);
    if norm == 0.0 {
        0.0
    } else {
        (re * re + im * im).sqrt() / norm
    }
}
