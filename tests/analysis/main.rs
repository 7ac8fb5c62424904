//! The analysis room: `dropmpi analyse` (src/analysis/) on synthetic runs the test writes itself,
//! through the solver's own snapshot writer, each with a known answer:
//! two separated clusters, a circular cap at a known angle on a wall, a
//! hexagonal lattice against a random arrangement, and a drop that leaves
//! the wall at a known time. Also the events on a plain series, and the
//! behind-the-wall check against the wall the solver builds.

#[path = "../support/mod.rs"]
mod support;

use dropmpi::analysis::events::{events, Sample};
use dropmpi::analysis::{analyse_dir, Options, RunAnalysis};
use dropmpi::domain::Domain;
use dropmpi::io::snapshot::{write_snapshot, SnapshotMeta};
use dropmpi::particles::{Kind, Particles};
use dropmpi::scene::schema::Scene;
use dropmpi::scene::wall::wall_particles;
use nalgebra::SVector;
use std::path::Path;
use support::{solver, Lcg};

type V2 = SVector<f64, 2>;

/// The tests here run one at a time: a test that starts a process (the
/// command-line one) while another thread has a snapshot open for writing
/// hands that file's descriptor, and with it HDF5's lock on the file, to the
/// child, and the writer's own read-back then fails with "unable to lock
/// file" until the child exits.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

/// Liquid density at T 0.4 and the hexagonal spacing that has it (m = 1).
const RHO: f64 = 1.775;

fn hex_spacing() -> f64 {
    (2.0 / (3f64.sqrt() * RHO)).sqrt()
}

/// Hexagonal lattice points inside `keep`, over a square of half-width `half` about `centre`.
fn hex_points(centre: V2, half: f64, keep: impl Fn(&V2) -> bool) -> Vec<V2> {
    let a = hex_spacing();
    let dy = a * 3f64.sqrt() / 2.0;
    let rows = (half / dy).ceil() as i64;
    let cols = (half / a).ceil() as i64 + 1;
    let mut out = Vec::new();
    for r in -rows..=rows {
        for c in -cols..=cols {
            let x = centre + V2::new((c as f64 + 0.5 * (r.rem_euclid(2)) as f64) * a, r as f64 * dy);
            if keep(&x) {
                out.push(x);
            }
        }
    }
    out
}

fn disk(centre: V2, radius: f64) -> Vec<V2> {
    hex_points(centre, radius + 1.0, |x| (x - centre).norm() <= radius)
}

/// A scene: the shipped impact (with its wall at y = 0) or formation (no wall).
fn scene(name: &str) -> (String, Scene) {
    let text = std::fs::read_to_string(support::scene(name)).unwrap();
    let scene = dropmpi::scene::parse(&text, &[]).unwrap();
    (text, scene)
}

/// One frame: fluid positions and velocities (wall particles from the scene are added).
struct Frame {
    time: f64,
    fluid: Vec<V2>,
    velocity: Vec<V2>,
}

impl Frame {
    fn at_rest(time: f64, fluid: Vec<V2>) -> Self {
        let velocity = vec![V2::zeros(); fluid.len()];
        Self { time, fluid, velocity }
    }
}

/// Write scene.toml and one snapshot per frame into `dir`, with the
/// solver's writer; every frame must have as many fluid particles.
fn write_run(dir: &Path, scene_name: &str, frames: &[Frame], units: Option<(f64, f64)>) {
    let (text, scene) = scene(scene_name);
    std::fs::create_dir_all(dir.join("snapshots")).unwrap();
    std::fs::write(dir.join("scene.toml"), text).unwrap();
    let physics = solver::physics::<2>(&scene, RHO);
    let domain = Domain::serial();
    let wall: Vec<V2> = scene.wall.as_ref().map(wall_particles::<2>).unwrap_or_default();
    for (step, f) in frames.iter().enumerate() {
        let mut p = Particles::<2>::default();
        for (k, (x, v)) in f.fluid.iter().zip(&f.velocity).enumerate() {
            p.push(k as u64, Kind::Fluid, 0, 1.0, *x, *v, 0.0);
        }
        for (k, x) in wall.iter().enumerate() {
            p.push((f.fluid.len() + k) as u64, Kind::Wall, -1, 1.0, *x, V2::zeros(), 0.0);
        }
        p.resize_derived(false, false, false);
        p.density.iter_mut().for_each(|r| *r = RHO);
        let meta = SnapshotMeta {
            time: f.time,
            step: step as u64,
            length_unit_m: units.map(|u| u.0),
            time_unit_s: units.map(|u| u.1),
            mass: scene.material.mass,
            h: scene.material.h,
            h_long: scene.material.h_long(),
        };
        let path = dir.join(format!("snapshots/snap_{step:08}.h5"));
        write_snapshot(&domain, &path, &p, &physics, &meta).unwrap();
    }
}

fn analyse(dir: &Path) -> RunAnalysis {
    analyse_dir(dir, &Options::default()).unwrap()
}

#[test]
fn two_separated_drops_are_two_clusters() {
    let _serial = one_at_a_time();
    let dir = support::scratch("analysis", "two");
    let mut fluid = disk(V2::new(-20.0, 0.0), 8.0);
    let small = disk(V2::new(20.0, 0.0), 5.0);
    let n_big = fluid.len();
    fluid.extend(&small);
    // Two lone particles, far from both drops.
    fluid.push(V2::new(0.0, 40.0));
    fluid.push(V2::new(0.0, -40.0));
    write_run(&dir, "formation.toml", &[Frame::at_rest(0.0, fluid.clone())], None);
    let a = analyse(&dir);
    let f = &a.snapshots[0];
    assert_eq!(f.clusters.len(), 2, "the two drops, not the lone particles");
    assert_eq!(f.clusters[0].particles, n_big);
    assert_eq!(f.clusters[1].particles, small.len());
    assert_eq!(f.lone, 2);
    assert_eq!(f.fragments, 1);
    let total = fluid.len() as f64;
    assert!((f.main.as_ref().unwrap().mass_fraction - n_big as f64 / total).abs() < 1e-12);
    assert!((a.fragments.max_mass_fraction - (small.len() + 2) as f64 / total).abs() < 1e-12);
    assert!((f.clusters[0].com[0] + 20.0).abs() < 0.5, "{:?}", f.clusters[0].com);
    assert!((f.clusters[1].com[0] - 20.0).abs() < 0.5);
    // The drops are a hexagonal lattice at rest: extent 2R within a spacing.
    assert!(
        (f.clusters[0].extent[0] - 16.0).abs() < 1.0,
        "{:?}",
        f.clusters[0].extent
    );
    // A gap of one missing row does separate: two half-planes 2 spacings apart.
    let a0 = hex_spacing();
    let split = hex_points(V2::zeros(), 10.0, |x| x[0].abs() > 0.9 * a0);
    let dir2 = support::scratch("analysis", "gap");
    write_run(&dir2, "formation.toml", &[Frame::at_rest(0.0, split)], None);
    assert_eq!(analyse(&dir2).snapshots[0].clusters.len(), 2);
}

/// A circular cap of radius R on the wall at contact angle theta: the circle's
/// centre at height y0 - R cos(theta) above the contact line y0.
fn cap(theta_deg: f64, radius: f64, y0: f64) -> Vec<V2> {
    let c = V2::new(0.0, y0 - radius * theta_deg.to_radians().cos());
    // A lattice row on the contact line.
    hex_points(V2::new(0.0, y0), 2.0 * radius + 2.0, |x| {
        (x - c).norm() <= radius && x[1] >= y0 - 1e-9
    })
}

#[test]
fn a_cap_on_the_wall_has_its_angle() {
    let _serial = one_at_a_time();
    for theta in [60.0, 100.0, 140.0] {
        let dir = support::scratch("analysis", &format!("cap{theta}"));
        // The contact line just inside the wall's core range (1.0).
        write_run(&dir, "impact.toml", &[Frame::at_rest(0.0, cap(theta, 25.0, 0.9))], None);
        let a = analyse(&dir);
        let angle = a.contact_angle_deg.expect("a drop at rest on the wall has an angle");
        assert!((angle - theta).abs() < 3.0, "cap at {theta} deg measured {angle:.2}");
        let main = a.snapshots[0].main.as_ref().unwrap();
        assert!(main.touching);
        // The contact line is the cap's chord at the lowest row.
        let chord = 2.0 * 25.0 * theta.to_radians().sin().min(1.0);
        if theta <= 90.0 {
            assert!(
                (main.contact_width - chord).abs() < 2.0,
                "{} vs {chord}",
                main.contact_width
            );
        }
    }
    // Two half caps of the same height, 120 deg on the left and 80 deg on the
    // right, as on a tilted wall: the side angles tell them apart.
    let height = 25.0 * (1.0 - 120f64.to_radians().cos());
    let right_radius = height / (1.0 - 80f64.to_radians().cos());
    let mut lopsided: Vec<V2> = cap(120.0, 25.0, 0.9).into_iter().filter(|x| x[0] < 0.0).collect();
    lopsided.extend(cap(80.0, right_radius, 0.9).into_iter().filter(|x| x[0] >= 0.0));
    let dir = support::scratch("analysis", "cap-lopsided");
    write_run(&dir, "impact.toml", &[Frame::at_rest(0.0, lopsided)], None);
    let a = analyse(&dir);
    let [left, right] = a.snapshots[0]
        .main
        .as_ref()
        .unwrap()
        .side_angles_deg
        .expect("side angles");
    println!("half caps 120 | 80 deg: side angles {left:.2} | {right:.2}");
    assert!(
        (left - 120.0).abs() < 3.0 && (right - 80.0).abs() < 3.0,
        "{left} {right}"
    );
    // A moving drop is not at rest: no static angle.
    let dir = support::scratch("analysis", "cap-moving");
    let fluid = cap(100.0, 25.0, 0.9);
    let velocity = (0..fluid.len())
        .map(|k| V2::new(0.0, if k % 2 == 0 { 0.1 } else { -0.1 }))
        .collect();
    write_run(
        &dir,
        "impact.toml",
        &[Frame {
            time: 0.0,
            fluid,
            velocity,
        }],
        None,
    );
    assert_eq!(analyse(&dir).contact_angle_deg, None);
}

#[test]
fn a_spherical_cap_has_its_angle_in_3d() {
    let _serial = one_at_a_time();
    use dropmpi::analysis::contact_angle::contact_angle;
    // A simple cubic lattice (spacing 0.8) cut to a spherical cap of radius 12.
    for theta in [70.0f64, 120.0] {
        let (r, s) = (12.0, 0.8);
        let centre = SVector::<f64, 3>::new(0.0, -r * theta.to_radians().cos(), 0.0);
        let n = (2.0 * r / s).ceil() as i64 + 1;
        let mut points = Vec::new();
        for i in -n..=n {
            for j in 0..=2 * n {
                for k in -n..=n {
                    let x = SVector::<f64, 3>::new(i as f64 * s, j as f64 * s, k as f64 * s);
                    if (x - centre).norm() <= r {
                        points.push(x);
                    }
                }
            }
        }
        let fit = contact_angle(&points).expect("a fit");
        assert!(
            (fit.angle_deg - theta).abs() < 3.0,
            "cap at {theta} deg measured {:.2}",
            fit.angle_deg
        );
        assert!((fit.radius - r).abs() < 1.0, "radius {}", fit.radius);
    }
}

#[test]
fn hexagonal_order_tells_a_crystal_from_a_random_arrangement() {
    let _serial = one_at_a_time();
    let dir = support::scratch("analysis", "hex");
    write_run(
        &dir,
        "formation.toml",
        &[Frame::at_rest(0.0, disk(V2::zeros(), 15.0))],
        None,
    );
    let crystal = analyse(&dir).order.psi6_median_first.unwrap();
    assert!(crystal > 0.99, "hexagonal lattice: |psi6| {crystal}");
    // Random positions at the same number density, from a fixed linear
    // congruential sequence (no random crate, the same every run).
    let n = disk(V2::zeros(), 15.0).len();
    let mut rng = Lcg(12345);
    let mut uniform = || rng.unit();
    let mut random = Vec::new();
    while random.len() < n {
        let x = V2::new(30.0 * uniform() - 15.0, 30.0 * uniform() - 15.0);
        if x.norm() <= 15.0 {
            random.push(x);
        }
    }
    let dir = support::scratch("analysis", "random");
    write_run(&dir, "formation.toml", &[Frame::at_rest(0.0, random)], None);
    let liquid = analyse(&dir).order.psi6_median_first.unwrap();
    assert!(liquid < 0.5, "random arrangement: |psi6| {liquid}");
}

/// A drop of radius 10 whose bottom is at `bottom` above the wall, widened by `stretch` along x.
fn drop_at(bottom: f64, stretch: f64) -> Vec<V2> {
    disk(V2::zeros(), 10.0)
        .into_iter()
        .map(|x| V2::new(x[0] * stretch, x[1] / stretch))
        .map(|x| x + V2::new(0.0, bottom + 10.0 / stretch))
        .collect()
}

#[test]
fn a_drop_that_leaves_the_wall_at_a_known_time() {
    let _serial = one_at_a_time();
    // Bottom heights (range 1.0): above, touching x3 (widest at t = 2),
    // lifting (crossing 1.0 half-way between t = 3 and 4), apex at t = 5,
    // falling, touching again two thirds of the way from t = 6 to 7.
    let bottoms = [2.0, 0.5, 0.5, 0.5, 1.5, 3.0, 2.0, 0.5, 0.5];
    let stretches = [1.0, 1.3, 1.6, 1.2, 1.0, 1.0, 1.0, 1.3, 1.1];
    let frames: Vec<Frame> = bottoms
        .iter()
        .zip(stretches)
        .enumerate()
        .map(|(k, (&b, s))| Frame::at_rest(k as f64, drop_at(b, s)))
        .collect();
    let dir = support::scratch("analysis", "lift");
    // Units: 1 length = 0.15 mm, 1 time = 0.5 ms.
    write_run(&dir, "impact.toml", &frames, Some((1.5e-4, 5e-4)));
    let a = analyse(&dir);
    // The lowest row of the hexagonal disk is not exactly at its nominal
    // bottom: read the sampled heights back.
    let bottom: Vec<f64> = a.snapshots.iter().map(|f| f.main.as_ref().unwrap().bottom).collect();
    let cross = |k: usize| (k - 1) as f64 + (bottom[k - 1] - 1.0) / (bottom[k - 1] - bottom[k]);
    let t0 = cross(1);
    assert!((a.run.first_contact_time.unwrap() - t0).abs() < 1e-9);
    let d = &a.main_drop;
    assert!(
        (d.lift_off_time.unwrap() - (cross(4) - t0)).abs() < 1e-9,
        "{:?}",
        d.lift_off_time
    );
    assert!((d.lift_off_ms.unwrap() - 0.5 * (cross(4) - t0)).abs() < 1e-9);
    assert!((d.max_spread_time.unwrap() - (2.0 - t0)).abs() < 1e-9);
    assert!((d.max_spread.unwrap() - a.snapshots[2].main.as_ref().unwrap().spread).abs() < 1e-12);
    assert!((d.apex_time.unwrap() - (5.0 - t0)).abs() < 1e-9);
    assert!((d.apex_height.unwrap() - bottom[5]).abs() < 1e-12);
    assert!((d.apex_mm.unwrap() - 0.15 * bottom[5]).abs() < 1e-9);
    assert!((d.second_contact_time.unwrap() - (cross(7) - t0)).abs() < 1e-9);
    assert!((d.second_max_spread_time.unwrap() - (7.0 - t0)).abs() < 1e-9);
    assert_eq!(a.fragments.max_count, 0);
    assert_eq!(a.checks.behind_wall_max, 0);
}

#[test]
fn the_thinnest_film_is_the_neck_between_the_rims() {
    let _serial = one_at_a_time();
    // A film 6 thick on the wall between two round rims of radius 8, with a
    // neck 2 thick, lifted 3 above the wall, between the film and the left rim.
    let rim = |x: &V2, cx: f64| (x - V2::new(cx, 9.0)).norm() <= 8.0;
    let film = |x: &V2| x[0].abs() <= 40.0 && x[1] <= 6.9;
    let neck = |x: &V2| (-48.0..=-40.0).contains(&x[0]) && x[1] >= 3.9 && x[1] <= 5.9;
    let fluid = hex_points(V2::new(0.0, 0.9), 70.0, |x| {
        x[1] >= 0.9 - 1e-9 && (rim(x, -55.0) || rim(x, 48.0) || film(x) || neck(x))
    });
    let dir = support::scratch("analysis", "film");
    write_run(&dir, "impact.toml", &[Frame::at_rest(0.0, fluid)], None);
    let a = analyse(&dir);
    assert_eq!(a.snapshots[0].clusters.len(), 1, "rims, film and neck are one drop");
    let thinnest = a.main_drop.thinnest_film_over_h.unwrap() * 5.0;
    // Rows of a hexagonal lattice fill a band 2 (+ one row) thick: 2-3 in thickness.
    assert!((1.8..=3.2).contains(&thinnest), "neck measured {thinnest:.2} thick");
}

#[test]
fn events_of_a_series() {
    let _serial = one_at_a_time();
    let s = |t: f64, bottom: f64, spread: f64| Sample {
        time: t,
        bottom,
        spread,
        com_height: bottom + 5.0,
    };
    // Never touches: no event.
    let none = events(&[s(0.0, 3.0, 1.0), s(1.0, 2.0, 1.0)], 1.0);
    assert_eq!(none.first_contact, None);
    assert_eq!(none.max_spread, None);
    // Touches and spreads to the end, never recoils: the largest, no lift-off.
    let spreading = events(&[s(0.0, 2.0, 1.0), s(1.0, 0.5, 2.0), s(2.0, 0.5, 3.0)], 1.0);
    assert_eq!(spreading.max_spread.unwrap().value, 3.0);
    assert_eq!(spreading.lift_off, None);
    // A first maximum recoiled from by 5 % counts, although a later spread is larger.
    let twice = events(
        &[s(0.0, 0.5, 1.0), s(1.0, 0.5, 10.0), s(2.0, 0.5, 9.0), s(3.0, 0.5, 12.0)],
        1.0,
    );
    assert_eq!(twice.max_spread.unwrap().time, 1.0);
    // A drop still rising at the end has no apex.
    let rising = events(&[s(0.0, 0.5, 1.0), s(1.0, 2.0, 1.0), s(2.0, 3.0, 1.0)], 1.0);
    assert!((rising.lift_off.unwrap() - (1.0 / 3.0)).abs() < 1e-12);
    assert_eq!(rising.apex, None);
    // A bottom past the range for one snapshot, then on the wall again, is no
    // flight: the lift-off is the departure that lasts MIN_FLIGHT_SAMPLES (3).
    let flicker = events(
        &[
            s(0.0, 0.5, 1.0),
            s(1.0, 0.5, 10.0),
            s(2.0, 1.5, 8.0),
            s(3.0, 0.5, 6.0),
            s(4.0, 1.5, 4.0),
            s(5.0, 2.0, 4.0),
            s(6.0, 3.0, 4.0),
        ],
        1.0,
    );
    assert!((flicker.lift_off.unwrap() - 3.5).abs() < 1e-12, "{flicker:?}");
    assert_eq!(flicker.second_contact, None);
    assert_eq!(flicker.max_spread.unwrap().time, 1.0);
}

#[test]
fn behind_the_wall_is_the_wall_the_solver_builds() {
    let _serial = one_at_a_time();
    let (_, scene) = scene("impact.toml");
    let w = scene.wall.as_ref().unwrap();
    let bottom_row = wall_particles::<2>(w)
        .iter()
        .map(|x| x[1])
        .fold(f64::INFINITY, f64::min);
    // A drop, one particle just below the bottom row the solver builds, and
    // one between that row and the row count times the spacing below the top
    // (behind the solver's wall, above the older, looser bound).
    let mut fluid = drop_at(0.5, 1.0);
    fluid.push(V2::new(5.0, bottom_row - 0.01));
    let looser = w.y - (w.rows as f64 - 1.0) * w.spacing;
    assert!(looser < bottom_row - 0.05);
    fluid.push(V2::new(-5.0, 0.5 * (bottom_row + looser)));
    // Past the wall's end a particle may fall freely.
    fluid.push(V2::new(w.x[1] + 10.0, -50.0));
    let dir = support::scratch("analysis", "behind");
    write_run(&dir, "impact.toml", &[Frame::at_rest(0.0, fluid)], None);
    let a = analyse(&dir);
    assert_eq!(a.checks.behind_wall_max, 2);
    assert!(a.checks.ids_once && a.checks.rows_constant && a.checks.finite);
    assert_eq!(a.checks.max_density, RHO);
}

#[test]
fn the_command_line_reports_json_and_refuses_a_non_run() {
    let _serial = one_at_a_time();
    let dir = support::scratch("analysis", "cli");
    write_run(
        &dir,
        "impact.toml",
        &[Frame::at_rest(0.0, cap(100.0, 20.0, 0.9))],
        Some((1.5e-4, 5e-4)),
    );
    let out = support::dropmpi(["analyse", dir.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let main = &json["main_drop"];
    for key in [
        "max_spread_mm",
        "max_spread_ms",
        "lift_off_ms",
        "apex_ms",
        "apex_mm",
        "second_contact_ms",
        "second_max_spread_mm",
    ] {
        assert!(main.get(key).is_some(), "main_drop.{key} missing");
    }
    // A drop at rest on the wall: spread, no lift-off, an angle near 100.
    assert!(main["max_spread_mm"].is_number());
    assert!(main["lift_off_ms"].is_null());
    assert!(json["fragments"]["count"].is_number() && json["fragments"]["max_mass_fraction"].is_number());
    assert!(json["order"]["psi6_median_first"].is_number() && json["order"].get("psi6_median_last").is_some());
    assert!((json["contact_angle_deg"].as_f64().unwrap() - 100.0).abs() < 3.0);
    let empty = support::scratch("analysis", "empty");
    let out = support::dropmpi(["analyse", empty.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        stderr.lines().filter(|l| l.starts_with("error:")).count(),
        1,
        "{stderr}"
    );
    assert!(stderr.contains("scene.toml"), "{stderr}");
}
