//! The fast subset of the validation (scripts/validate.sh has the full one),
//! through whole runs of the binary: the formation block ends round, the
//! Laplace law's slope is positive and linear at three radii, the slow
//! impact's events come in their order, and the 3D path runs end to end.

use crate::support::{self, Snapshot};
use std::path::Path;

/// A serial run of the shipped scene `name` with these sets, into `out`;
/// it must end normally.
fn run(name: &str, sets: &[&str], out: &Path) {
    let scene = support::scene(name);
    let mut args = vec![scene.clone()];
    for s in support::whole_run_sets(&scene, sets) {
        args.push("--set".into());
        args.push(s);
    }
    args.push("--output".into());
    args.push(out.display().to_string());
    support::assert_success(&support::dropmpi(&args));
}

/// docs/model.md §23: the 400-particle block at spacing 0.8 becomes a round drop
/// (m4 below 0.05, from 0.43) with centre density 1.75-1.80, and no particle is lost.
#[test]
fn formation_ends_round() {
    let out = support::scratch("run", "formation").join("out");
    run("formation.toml", &[], &out);
    let file = Snapshot::open(&out.join("snapshots/snap_00010000.h5"));
    let x = file.rows("position");
    let rho = file.column::<f64>("density");
    assert_eq!(x.nrows(), 400);
    let points: Vec<[f64; 2]> = (0..x.nrows()).map(|k| [x[(k, 0)], x[(k, 1)]]).collect();
    let m4 = dropmpi::diagnostics::fourfold_mode(&points);
    let (cx, cy) = (
        points.iter().map(|p| p[0]).sum::<f64>() / 400.0,
        points.iter().map(|p| p[1]).sum::<f64>() / 400.0,
    );
    let centre: Vec<f64> = (0..400)
        .filter(|&k| ((points[k][0] - cx).powi(2) + (points[k][1] - cy).powi(2)).sqrt() < 3.0)
        .map(|k| rho[k])
        .collect();
    let centre_density = centre.iter().sum::<f64>() / centre.len() as f64;
    println!(
        "formation: m4 {m4:.4}, centre density {centre_density:.4} over {} particles",
        centre.len()
    );
    assert!(m4 < 0.05, "m4 = {m4}");
    assert!(
        (1.75..=1.80).contains(&centre_density),
        "centre density {centre_density}"
    );
    let x0 = Snapshot::open(&out.join("snapshots/snap_00000000.h5")).rows("position");
    let p0: Vec<[f64; 2]> = (0..x0.nrows()).map(|k| [x0[(k, 0)], x0[(k, 1)]]).collect();
    assert!((dropmpi::diagnostics::fourfold_mode(&p0) - 0.43).abs() < 0.01);
}

/// Centre pressure and radius of the relaxed drop in the last snapshot, as
/// scripts/validate/laplace.py measures them: R = sqrt(N / (pi rho_c)) with
/// rho_c the mean density within R/2 of the centroid, p_c the mean vdW
/// pressure there.
fn centre_pressure(out: &Path) -> (f64, f64) {
    let file = Snapshot::open(&support::last_snapshot(out));
    let x = file.rows("position");
    let rho = file.column::<f64>("density");
    let p = file.column::<f64>("pressure");
    let n = rho.len();
    let (cx, cy) = (x.column(0).sum() / n as f64, x.column(1).sum() / n as f64);
    let r: Vec<f64> = (0..n).map(|k| (x[(k, 0)] - cx).hypot(x[(k, 1)] - cy)).collect();
    let mut radius = 0.5 * r.iter().cloned().fold(0.0, f64::max);
    let mean_inside = |values: &ndarray::Array1<f64>, radius: f64| {
        let inside: Vec<f64> = (0..n).filter(|&k| r[k] < 0.5 * radius).map(|k| values[k]).collect();
        inside.iter().sum::<f64>() / inside.len() as f64
    };
    for _ in 0..3 {
        radius = (n as f64 / (std::f64::consts::PI * mean_inside(&rho, radius))).sqrt();
    }
    (radius, mean_inside(&p, radius))
}

#[test]
fn laplace_slope_is_positive_and_linear_at_three_radii() {
    let dir = support::scratch("run", "laplace");
    let mut points = Vec::new();
    for diameter in ["18.05", "25.5", "36.1"] {
        let out = dir.join(diameter);
        let d = format!("drop.0.diameter={diameter}");
        run(
            "validate/laplace.toml",
            &[&d, "relax.steps=2000", "run.steps=200"],
            &out,
        );
        points.push(centre_pressure(&out));
    }
    // Least squares p = p0 + gamma / R.
    let xs: Vec<f64> = points.iter().map(|p| 1.0 / p.0).collect();
    let ys: Vec<f64> = points.iter().map(|p| p.1).collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    let gamma = sxy / sxx;
    let p0 = my - gamma * mx;
    let ss_res: f64 = xs.iter().zip(&ys).map(|(x, y)| (y - p0 - gamma * x).powi(2)).sum();
    let ss_tot: f64 = ys.iter().map(|y| (y - my).powi(2)).sum();
    let r2 = 1.0 - ss_res / ss_tot;
    println!("Laplace: points {points:?}, gamma {gamma:.3}, p0 {p0:.4}, R^2 {r2:.4}");
    // Pressure falls as the drop grows: a positive slope, on a straight line.
    assert!(
        ys[0] > ys[1] && ys[1] > ys[2],
        "centre pressures {ys:?} do not fall with R"
    );
    assert!(
        gamma > 1.0 && gamma < 4.0,
        "gamma {gamma} (the full validation measures 2.30)"
    );
    assert!(r2 > 0.95, "R^2 = {r2}");
}

/// The paper-sized drop (484 particles) at 0.3 m/s: contact, maximum spread,
/// recoil, lift-off and a second contact, in that order (docs/impact-notes.md
/// has the times of this run, from scripts/impact-scan.sh).
#[test]
fn slow_impact_spreads_recoils_lifts_off_and_lands_again() {
    let out = support::scratch("run", "impact-slow").join("out");
    run(
        "impact.toml",
        &[
            "drop.0.diameter=19.8",
            "domain.min=[-200.0,-10.0]",
            "domain.max=[200.0,300.0]",
            "wall.x=[-150.0,150.0]",
            "units.speed=\"0.3 m/s\"",
            // The adhesion-free wall this sequence was measured on
            // (docs/impact-notes.md), not the shipped 100 deg wall.
            "wall.contact_angle=180",
        ],
        &out,
    );
    let c = support::diagnostics(&out);
    let (t, spread, bottom) = (&c["time_ms"], &c["spread_diameter_mm"], &c["bottom_height"]);
    let range = 1.0; // wall.range of impact.toml
    let contact = bottom.iter().position(|&b| b < range * (1.0 - 1e-9)).expect("contact");
    let lift = (contact..t.len()).find(|&k| bottom[k] > range && bottom[k..].iter().take(20).all(|&b| b > range));
    let lift = lift.expect("lift-off");
    let max_spread = (contact..lift)
        .max_by(|&a, &b| spread[a].total_cmp(&spread[b]))
        .unwrap();
    let second = (lift..t.len()).find(|&k| bottom[k] < range).expect("second contact");
    println!(
        "contact {:.2} ms, max spread {:.2} mm at {:.2} ms, lift-off {:.2} ms, second contact {:.2} ms",
        t[contact], spread[max_spread], t[max_spread], t[lift], t[second]
    );
    assert!(t[contact] < 1.0);
    assert!(
        (5.0..12.0).contains(&t[max_spread]),
        "max spread at {} ms",
        t[max_spread]
    );
    assert!(
        spread[max_spread] > 1.5 * spread[0],
        "spread ratio {}",
        spread[max_spread] / spread[0]
    );
    // Recoil: the spread shrinks well below its maximum before lift-off.
    let recoiled = spread[max_spread..lift].iter().cloned().fold(f64::MAX, f64::min);
    assert!(recoiled < 0.6 * spread[max_spread], "recoil to {recoiled}");
    assert!(
        t[lift] > t[max_spread] && t[second] > t[lift] + 10.0,
        "lift-off {} ms, second contact {} ms",
        t[lift],
        t[second]
    );
}

/// The 3D path end to end: a small ball on a 3D wall, a few steps, N x 3 rows.
#[test]
fn small_3d_impact_runs() {
    let out = support::scratch("run", "impact3d").join("out");
    run(
        "impact3d.toml",
        &[
            "drop.0.diameter=8.0",
            "relax.steps=20",
            "wall.x=[-8.0,8.0]",
            "wall.z=[-8.0,8.0]",
            "run.end_time=0.5",
        ],
        &out,
    );
    let file = Snapshot::open(&support::last_snapshot(&out));
    assert_eq!(file.attr::<u64>("dimension"), 3);
    let x = file.rows("position");
    let kind = file.column::<u8>("kind");
    assert_eq!(x.ncols(), 3);
    let n_fluid = kind.iter().filter(|&&k| k == 0).count();
    // A ball of diameter 8 at spacing 0.83: about (pi/6) (8/0.83)^3 = 469 lattice points.
    assert!((400..=520).contains(&n_fluid), "{n_fluid} fluid particles");
    let time = file.attr::<f64>("time");
    assert!((time - 0.5).abs() < 1e-12, "ended at t = {time}");
}
