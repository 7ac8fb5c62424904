//! Command-line tests of the release binary: bad input gets one clear line and
//! exit 2 with no output written; a state that goes bad stops with exit 3 and
//! keeps the last good snapshot; the formation scene ends round. (One rank
//! against several: tests/parallel.rs.)

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_dropmpi");

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dropmpi-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run dropmpi")
}

/// A small valid scene; `extra` is appended (later keys in new tables).
fn scene_text(output: &Path, body: &str) -> String {
    format!(
        "dimension = 2\n[output]\ndir = \"{}\"\n[run]\nsteps = 20\n{body}\n",
        output.display()
    )
}

const DROP: &str = "[[drop]]\nshape = \"block\"\nn = [6, 6]\ncenter = [0.0, 0.0]\n[attraction]\n[thermostat]\n";

/// Write a scene, run `dropmpi` on it, and check the bad-input contract:
/// exit 2, exactly one stderr line naming the file, the key and what is
/// allowed, and no output directory.
fn expect_bad(name: &str, body: &str, key: &str, extra_args: &[&str]) -> String {
    let dir = scratch(name);
    let out = dir.join("out");
    let file = dir.join("scene.toml");
    std::fs::write(&file, scene_text(&out, body)).unwrap();
    let mut args = vec![file.to_str().unwrap()];
    args.extend_from_slice(extra_args);
    let result = run(&args);
    let stderr = String::from_utf8_lossy(&result.stderr).to_string();
    assert_eq!(result.status.code(), Some(2), "{name}: exit code; stderr: {stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{name}: one line expected, got {lines:?}");
    let line = lines[0];
    assert!(line.starts_with("error: "), "{name}: {line}");
    assert!(line.contains(file.to_str().unwrap()), "{name}: file missing in {line}");
    assert!(
        line.contains(&format!(": {key}: ")),
        "{name}: key {key} missing in {line}"
    );
    assert!(line.contains("allowed: "), "{name}: allowed missing in {line}");
    assert!(!out.exists(), "{name}: output was written");
    line.to_string()
}

#[test]
fn unknown_key() {
    let line = expect_bad(
        "unknown",
        &format!("[material]\nsmoothing = 2.0\n{DROP}"),
        "material.smoothing",
        &[],
    );
    assert!(line.contains("unknown field"), "{line}");
}

#[test]
fn wrong_type() {
    let line = expect_bad("type", &format!("[material]\nh = \"big\"\n{DROP}"), "material.h", &[]);
    assert!(line.contains("invalid type"), "{line}");
}

#[test]
fn missing_file() {
    let result = run(&["/nonexistent/scene.toml"]);
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(2));
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("/nonexistent/scene.toml: (file): cannot read the scene"),
        "{stderr}"
    );
}

#[test]
fn empty_scene() {
    let dir = scratch("empty");
    let file = dir.join("empty.toml");
    std::fs::write(&file, "\n  \n").unwrap();
    let result = run(&[file.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(2));
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("(scene): the scene is empty"), "{stderr}");
}

#[test]
fn no_drops() {
    expect_bad("nodrops", "[attraction]\n", "drop", &[]);
}

#[test]
fn long_smoothing_length_not_above_h() {
    let line = expect_bad(
        "hlong",
        &format!("[material]\nh = 2.5\nh_long = 2.5\n{DROP}"),
        "material.h_long",
        &[],
    );
    assert!(line.contains("H = 2.5 is not larger than h = 2.5"), "{line}");
}

#[test]
fn temperature_above_critical() {
    let line = expect_bad(
        "tc",
        &format!("[material]\ntemperature = 1.2\n{DROP}"),
        "material.temperature",
        &[],
    );
    assert!(line.contains("1.18519"), "{line}");
}

#[test]
fn spacing_outside_liquid_window() {
    let body = DROP.replace("n = [6, 6]", "n = [6, 6]\nspacing = 0.9");
    let line = expect_bad("spacing", &body, "drop.0.spacing", &[]);
    // The window at T 0.4, h 2.5: spinodal side 0.822 (docs/model.md §22).
    assert!(line.contains("< spacing < 0.82"), "{line}");
}

#[test]
fn drop_overlapping_wall() {
    let body = format!("{DROP}[wall]\ny = 0.0\nx = [-10.0, 10.0]\nstrength = 15.0\n");
    let line = expect_bad("overlap", &body, "drop.0.center", &[]);
    assert!(line.contains("overlaps the wall"), "{line}");
}

#[test]
fn fixed_dt_above_stability_limit() {
    let body = format!("[time]\nmode = \"fixed\"\ndt = 0.5\n{DROP}");
    let line = expect_bad("dt", &body, "time.dt", &[]);
    assert!(line.contains("above the stability limit"), "{line}");
}

#[test]
fn negative_viscosity() {
    let body = format!("{DROP}[viscosity]\nshear = -0.1\n");
    let line = expect_bad("visc", &body, "viscosity.shear", &[]);
    assert!(line.contains("-0.1 is negative"), "{line}");
}

#[test]
fn bad_override() {
    expect_bad("override", DROP, "--set", &["--set", "drop.7.n=[2,2]"]);
}

#[test]
fn override_changes_a_value() {
    let dir = scratch("override-ok");
    let out = dir.join("out");
    let file = dir.join("scene.toml");
    std::fs::write(&file, scene_text(&out, DROP)).unwrap();
    let result = run(&[
        file.to_str().unwrap(),
        "--set",
        "run.steps=3",
        "--set",
        "drop.0.velocity=[0.5,0.0]",
    ]);
    assert_eq!(
        result.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let resolved = std::fs::read_to_string(out.join("scene.toml")).unwrap();
    assert!(resolved.contains("steps = 3"), "{resolved}");
    assert!(resolved.contains("velocity = [0.5, 0.0]"), "{resolved}");
    assert!(out.join("snapshots/snap_00000003.h5").exists());
}

#[test]
fn paper_wall_is_refused_with_its_barrier() {
    let result = run(&["check", concat!(env!("CARGO_MANIFEST_DIR"), "/input/impact-paper.toml")]);
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(2), "{stderr}");
    // docs/model.md §24: barrier 1.46 per particle against 0.5 U^2 = 2.05 (plus the fall).
    assert!(stderr.contains("barrier 1.456"), "{stderr}");
    assert!(stderr.contains("kinetic energy per particle 2.1"), "{stderr}");
}

/// A collapsing 44x44 block (no relaxation) focuses into the density pole:
/// the run must stop with exit 3 naming particle, step and quantity, and keep
/// the last good state as a snapshot.
#[test]
fn density_pole_stops_the_run_and_keeps_the_last_good_state() {
    let dir = scratch("pole");
    let out = dir.join("out");
    let file = dir.join("scene.toml");
    let body = "[time]\nmode = \"fixed\"\ndt = 0.01\n[[drop]]\nshape = \"block\"\nn = [44, 44]\ncenter = [0.0, 0.0]\n[attraction]\n[artificial_viscosity]\n[anti_clumping]\n[thermostat]\n";
    std::fs::write(&file, scene_text(&out, body).replace("steps = 20", "steps = 1000")).unwrap();
    let result = run(&[file.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(3), "{stderr}");
    let line = stderr.lines().find(|l| l.starts_with("error:")).expect("an error line");
    let step: u64 = line
        .split("at step ")
        .nth(1)
        .unwrap()
        .split(':')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(line.contains(": particle ") && line.contains("density"), "{line}");
    let kept = out.join(format!("snapshots/snap_{:08}.h5", step - 1));
    assert!(kept.exists(), "last good snapshot {kept:?} missing: {line}");
    let rho = hdf5::File::open(&kept)
        .unwrap()
        .dataset("particles/density")
        .unwrap()
        .read_1d::<f64>()
        .unwrap();
    let max = rho.iter().cloned().fold(f64::MIN, f64::max);
    assert!(max < 1.98 && max > 1.9, "last good state max density {max}");
}

#[test]
fn leaving_the_domain_stops_the_run() {
    let dir = scratch("domain");
    let out = dir.join("out");
    let file = dir.join("scene.toml");
    let body = format!(
        "[domain]\nmin = [-8.0, -8.0]\nmax = [8.0, 8.0]\n{}",
        DROP.replace("center = [0.0, 0.0]", "center = [0.0, 0.0]\nvelocity = [3.0, 0.0]")
    );
    std::fs::write(&file, scene_text(&out, &body).replace("steps = 20", "steps = 400")).unwrap();
    let result = run(&[file.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(3), "{stderr}");
    assert!(stderr.contains("left the domain"), "{stderr}");
}

/// `domain.escape = "exclude"`: the particles that leave the box are frozen
/// just outside it as kind 2 (one warning each), the run goes on to its end,
/// and the fluid count falls by as many.
#[test]
fn leaving_the_domain_with_escape_exclude_excludes_the_particles() {
    let dir = scratch("domain-exclude");
    let out = dir.join("out");
    let file = dir.join("scene.toml");
    let body = format!(
        "[domain]\nmin = [-8.0, -8.0]\nmax = [8.0, 8.0]\nescape = \"exclude\"\n{}",
        DROP.replace("center = [0.0, 0.0]", "center = [0.0, 0.0]\nvelocity = [3.0, 0.0]")
    );
    std::fs::write(&file, scene_text(&out, &body).replace("steps = 20", "steps = 400")).unwrap();
    let result = run(&[file.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(0), "{stderr}");
    let warnings = stderr.matches("excluded from the run").count();
    assert!(warnings > 0, "{stderr}");
    let last = hdf5::File::open(out.join("snapshots/snap_00000400.h5")).unwrap();
    let kind = last.dataset("particles/kind").unwrap().read_1d::<u8>().unwrap();
    let x = last.dataset("particles/position").unwrap().read_2d::<f64>().unwrap();
    let excluded: Vec<usize> = (0..kind.len()).filter(|&i| kind[i] == 2).collect();
    assert_eq!(excluded.len(), warnings, "one warning per excluded particle");
    for &i in &excluded {
        // Frozen where it left: beyond the face, by less than one step's travel.
        assert!(x[[i, 0]] > 8.0 && x[[i, 0]] < 8.5, "particle {i} at {}", x[[i, 0]]);
    }
    let csv = read_csv(&out.join("diagnostics.csv"));
    let n_fluid = csv["n_fluid"].clone();
    assert_eq!(n_fluid[0] as usize - *n_fluid.last().unwrap() as usize, excluded.len());
    assert_eq!(*csv["n_excluded"].last().unwrap() as usize, excluded.len());
    // Each keeps the velocity it left with (moving out, +x), so the momentum
    // it carried stays in the budget: no wall, no gravity, so it is constant.
    let v = last.dataset("particles/velocity").unwrap().read_2d::<f64>().unwrap();
    for &i in &excluded {
        assert!(v[[i, 0]] > 0.0, "particle {i} has velocity {}", v[[i, 0]]);
    }
    let px = &csv["momentum_x"];
    let drift = px.iter().map(|p| (p - px[0]).abs()).fold(0.0, f64::max);
    assert!(
        drift <= 1e-10 * px[0].abs(),
        "momentum_x drifted by {drift:e} of {}",
        px[0]
    );
    assert!(csv["excluded_energy"].last().unwrap().abs() > 0.0);
}

/// docs/model.md §23: the 400-particle block at spacing 0.8 becomes a round drop
/// (m4 below 0.05, from 0.43) with centre density 1.75-1.80, and no particle is lost.
#[test]
fn formation_ends_round() {
    let dir = scratch("formation");
    let out = dir.join("out");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/input/formation.toml");
    let result = run(&[scene, "--output", out.to_str().unwrap()]);
    assert_eq!(
        result.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let file = hdf5::File::open(out.join("snapshots/snap_00010000.h5")).unwrap();
    let x = file.dataset("particles/position").unwrap().read_2d::<f64>().unwrap();
    let rho = file.dataset("particles/density").unwrap().read_1d::<f64>().unwrap();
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
    let first = hdf5::File::open(out.join("snapshots/snap_00000000.h5")).unwrap();
    let x0 = first.dataset("particles/position").unwrap().read_2d::<f64>().unwrap();
    let p0: Vec<[f64; 2]> = (0..x0.nrows()).map(|k| [x0[(k, 0)], x0[(k, 1)]]).collect();
    assert!((dropmpi::diagnostics::fourfold_mode(&p0) - 0.43).abs() < 0.01);
}

/// The 3D path end to end: a small ball on a 3D wall, a few steps, N x 3 rows.
#[test]
fn small_3d_impact_runs() {
    let dir = scratch("impact3d");
    let out = dir.join("out");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/input/impact3d.toml");
    let result = run(&[
        scene,
        "--set",
        "drop.0.diameter=8.0",
        "--set",
        "relax.steps=20",
        "--set",
        "wall.x=[-8.0,8.0]",
        "--set",
        "wall.z=[-8.0,8.0]",
        "--set",
        "run.end_time=0.5",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        result.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let snaps: Vec<_> = std::fs::read_dir(out.join("snapshots"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "h5"))
        .collect();
    let last = snaps.iter().max().unwrap();
    let file = hdf5::File::open(last).unwrap();
    assert_eq!(file.attr("dimension").unwrap().read_scalar::<u64>().unwrap(), 3);
    let x = file.dataset("particles/position").unwrap().read_2d::<f64>().unwrap();
    let kind = file.dataset("particles/kind").unwrap().read_1d::<u8>().unwrap();
    assert_eq!(x.ncols(), 3);
    let n_fluid = kind.iter().filter(|&&k| k == 0).count();
    // A ball of diameter 8 at spacing 0.83: about (pi/6) (8/0.83)^3 = 469 lattice points.
    assert!((400..=520).contains(&n_fluid), "{n_fluid} fluid particles");
    let time = file.attr("time").unwrap().read_scalar::<f64>().unwrap();
    assert!((time - 0.5).abs() < 1e-12, "ended at t = {time}");
}

/// An I/O error on one rank ends the whole job with a non-zero exit, never a
/// hang (`timeout` turns a hang into exit 124, which fails the test).
#[test]
fn io_error_with_two_ranks_ends_the_job() {
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/input/formation.toml");
    let result = Command::new("timeout")
        .args([
            "120",
            "mpirun",
            "-n",
            "2",
            BIN,
            scene,
            "--set",
            "run.steps=5",
            "--output",
            "/proc/dropmpi-cannot-write-here",
        ])
        .env("RUST_LOG", "warn")
        .output()
        .expect("timeout and mpirun");
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cannot create"), "{stderr}");
}

/// Columns of a diagnostics.csv by name.
fn read_csv(path: &Path) -> std::collections::HashMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let names: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
    let mut cols: std::collections::HashMap<String, Vec<f64>> = names.iter().map(|n| (n.clone(), Vec::new())).collect();
    for line in lines {
        for (name, value) in names.iter().zip(line.split(',')) {
            cols.get_mut(name).unwrap().push(value.parse().unwrap());
        }
    }
    cols
}

/// The paper-sized drop (484 particles) at 0.3 m/s: contact, maximum spread,
/// recoil, lift-off and a second contact, in that order (docs/impact-notes.md
/// has the times of this run, from scripts/impact-scan.sh).
#[test]
fn slow_impact_spreads_recoils_lifts_off_and_lands_again() {
    let dir = scratch("impact-slow");
    let out = dir.join("out");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/input/impact.toml");
    let result = run(&[
        scene,
        "--set",
        "drop.0.diameter=19.8",
        "--set",
        "domain.min=[-200.0,-10.0]",
        "--set",
        "domain.max=[200.0,300.0]",
        "--set",
        "wall.x=[-150.0,150.0]",
        "--set",
        "units.speed=\"0.3 m/s\"",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        result.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let c = read_csv(&out.join("diagnostics.csv"));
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
