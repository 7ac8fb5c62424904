//! Diagnostics (src/diagnostics.rs): the four-fold shape mode of a square
//! and of a disk, and `measure` on a handful of hand-placed particles in a
//! serial domain, every sum against its value worked out by hand.

use dropmpi::diagnostics::{fourfold_mode, measure, Diagnostics};
use dropmpi::domain::Domain;
use dropmpi::neighbors::build;
use dropmpi::particles::{Kind, Particles};
use dropmpi::physics::anti_clumping::AntiClumping;
use dropmpi::physics::core::HooverCore;
use dropmpi::physics::gravity::Gravity;
use dropmpi::physics::wall::Wall;
use dropmpi::physics::Physics;
use dropmpi::scene::init::drop_lattice;
use dropmpi::scene::schema::{Drop, Placement, Shape};
use nalgebra::SVector;

use crate::support::Lcg;
use crate::{bare_physics, permuted};

#[test]
fn fourfold_mode_of_square_and_disk() {
    let s = 0.8;
    let square: Vec<[f64; 2]> = (0..400)
        .map(|k| [(k % 20) as f64 * s + 3.0, (k / 20) as f64 * s - 7.0])
        .collect();
    let m_square = fourfold_mode(&square);
    // Rotating by any angle leaves the modulus unchanged.
    let (c, sn) = (0.3f64.cos(), 0.3f64.sin());
    let rotated: Vec<[f64; 2]> = square
        .iter()
        .map(|p| [c * p[0] - sn * p[1], sn * p[0] + c * p[1]])
        .collect();
    let m_rot = fourfold_mode(&rotated);
    let disk = Drop {
        shape: Shape::Disk,
        n: None,
        diameter: Some(18.0),
        spacing: s,
        center: vec![0.0, 0.0],
        velocity: None,
        place: Placement::Center,
        gap: None,
        stretch: 1.0,
    };
    let disk_pts: Vec<[f64; 2]> = drop_lattice::<2>(&disk).iter().map(|x| [x[0], x[1]]).collect();
    let m_disk = fourfold_mode(&disk_pts);
    println!(
        "m4: 20x20 square {m_square:.5} (rotated {m_rot:.5}); disk lattice of {} points {m_disk:.5}",
        disk_pts.len()
    );
    assert!((m_square - 0.43).abs() < 0.01, "square m4 = {m_square}, spec 0.43");
    assert!(
        (m_rot - m_square).abs() < 1e-12,
        "m4 not rotation invariant: {m_rot} vs {m_square}"
    );
    assert!(
        disk_pts.len() > 350,
        "disk of diameter 18 at spacing 0.8 has {} points",
        disk_pts.len()
    );
    assert!(m_disk < 0.05, "disk m4 = {m_disk}, spec below 0.05");
}

// ---- measure: the sums by hand ----

type V = SVector<f64, 2>;

/// Anti-clumping and wall cores of strength 4 and range 1 (a pair at r = 0.5
/// holds (4/4)(1 - 0.25)^4 = 81/256, at r^2 = 0.5 (1 - 0.5)^4 = 1/16), and
/// gravity g = 0.5.
fn physics() -> Physics<2> {
    let core = HooverCore {
        strength: 4.0,
        range: 1.0,
    };
    Physics {
        anti_clumping: Some(AntiClumping { core }),
        wall: Some(Wall {
            core,
            adhesion: None,
            plane: None,
        }),
        gravity: Some(Gravity { g: 0.5, incline: 0.0 }),
        ..bare_physics()
    }
}

/// A 3 x 3 block at spacing 1 (x 0..2, y 2..4), one more particle E at
/// (0.5, 2) between two of its bottom row, a lone particle L far away, a
/// wall particle W under the block and an excluded particle X:
///
/// | particle | m | v | u | rho |
/// |---|---|---|---|---|
/// | block (9) | 1 | (1, 0) | 0.25 | 1.7 |
/// | E | 1 | (0, 2) | 0.25 | 1.8 |
/// | L at (40, 10) | 2 | (1, 0) | -0.5 | 0.5 |
/// | W at (1, 1.5) | 1 | 0 | 0 | 5 (a wall's: not counted) |
/// | X at (100, 100) | 1 | (2, 0) | 1 | 9 (not counted) |
fn handful() -> Particles<2> {
    let mut p = Particles::<2>::default();
    let mut rho = Vec::new();
    let mut id = 0u64;
    let mut add = |p: &mut Particles<2>, kind, m, x: V, v: V, u, r| {
        p.push(id, kind, 0, m, x, v, u);
        rho.push(r);
        id += 1;
    };
    for y in [2.0, 3.0, 4.0] {
        for x in [0.0, 1.0, 2.0] {
            add(&mut p, Kind::Fluid, 1.0, V::new(x, y), V::new(1.0, 0.0), 0.25, 1.7);
        }
    }
    add(&mut p, Kind::Fluid, 1.0, V::new(0.5, 2.0), V::new(0.0, 2.0), 0.25, 1.8);
    add(
        &mut p,
        Kind::Fluid,
        2.0,
        V::new(40.0, 10.0),
        V::new(1.0, 0.0),
        -0.5,
        0.5,
    );
    add(&mut p, Kind::Wall, 1.0, V::new(1.0, 1.5), V::zeros(), 0.0, 5.0);
    add(
        &mut p,
        Kind::Excluded,
        1.0,
        V::new(100.0, 100.0),
        V::new(2.0, 0.0),
        1.0,
        9.0,
    );
    p.resize_derived(false, false, false);
    p.density.copy_from_slice(&rho);
    p
}

fn measured(p: &Particles<2>, wall_top: Option<f64>) -> Diagnostics {
    let physics = physics();
    let nl = build(p, &physics.cutoffs(), &V::new(-10.0, -10.0), 1);
    measure(&Domain::serial(), p, &physics, &nl, wall_top)
}

#[test]
fn measure_sums_a_handful_of_particles_as_by_hand() {
    let d = measured(&handful(), Some(1.5));
    println!("{d:?}");
    // Kinetic: 9 x 0.5 + 0.5 x 4 + 0.5 x 2 x 1 (the lone particle's mass 2).
    assert_eq!(d.kinetic_energy, 7.5);
    // Internal: 9 x 0.25 + 0.25 + 2 x (-0.5).
    assert_eq!(d.internal_energy, 1.5);
    // Potential: E's two core pairs at r = 0.5, each once (2 x 81/256); the
    // wall W against (1, 2) at r = 0.5 (81/256) and against E at r^2 = 0.5
    // (1/16); gravity 0.5 x sum m y = 0.5 x (27 + 2 + 2 x 10).
    let cores = 2.0 * 0.31640625;
    let wall = 0.31640625 + 0.0625;
    assert_eq!(d.potential_energy, cores + wall + 24.5);
    assert_eq!(d.potential_energy, 25.51171875);
    assert_eq!(d.total_energy, 7.5 + 1.5 + 25.51171875);
    // Fluid momentum (9, 0) + (0, 2) + (2, 0), and the excluded particle's (2, 0).
    assert_eq!(d.momentum, vec![13.0, 2.0]);
    // Centre of mass of the fluid (mass 12): x (9 + 0.5 + 80) / 12, y (27 + 2 + 20) / 12.
    assert_eq!(d.center_of_mass, vec![89.5 / 12.0, 49.0 / 12.0]);
    assert_eq!(d.n_fluid, 11);
    assert_eq!(d.n_excluded, 1);
    // What X carries off: 0.5 x 1 x 4 + 1 x 1.
    assert_eq!(d.excluded_energy, 3.0);
    // The densest fluid particle is E (not the wall's 5, not X's 9).
    assert_eq!(d.max_density, 1.8);
    // Spread and heights over the attached particles (the block and E each
    // have at least 5 fluid neighbours inside h = 2.5; L has none): x 0..2,
    // y 2..4, above the wall surface at 1.5.
    assert_eq!(d.spread_diameter, 2.0);
    assert_eq!(d.apex_height, 2.5);
    assert_eq!(d.bottom_height, 0.5);
    // Without a wall the heights are above y = 0.
    let free = measured(&handful(), None);
    assert_eq!((free.apex_height, free.bottom_height), (4.0, 2.0));
}

#[test]
fn measure_does_not_depend_on_the_storage_order() {
    let p = handful();
    let reference = measured(&p, Some(1.5));
    let mut rng = Lcg::new(5);
    for _ in 0..5 {
        let perm = rng.permutation(p.len());
        let mut q = permuted(&p, &perm);
        q.resize_derived(false, false, false);
        for (slot, &k) in perm.iter().enumerate() {
            q.density[slot] = p.density[k];
        }
        assert_eq!(measured(&q, Some(1.5)), reference, "storage order {perm:?}");
    }
}
