//! The stress suite (issue 6, docs/stability.md): every scene of
//! input/stress/ on 1 and 2 ranks, with the criteria asserted on both:
//!
//! - the run ends the way docs/stability.md says: normally, or stopped with
//!   the documented error (exit 3, one `error:` line naming step, particle
//!   and quantity, the last good state written, `run-status` saying so);
//!   never a panic or a hang (every run has a timeout);
//! - no NaN in the diagnostics, and the densest particle stays below 1/b;
//! - no fluid particle behind the wall, in any snapshot;
//! - the particle count is conserved (fluid plus excluded), every id once;
//! - without wall and gravity, the momentum stays what it was to rounding;
//! - in energy mode the energy budget (total plus what excluded particles
//!   carried off) closes within the tolerance stated per scene;
//! - 1 and 2 ranks give the same diagnostics bit for bit.
//!
//! The runs here are the short variants (`--set run.steps=...`); the full
//! scenes, and the limits behind them, are run by scripts/stability.sh.
//! `STRESS_LONG=1 scripts/test.sh` runs the long scene to its 10^5 steps.

mod common;

use common::{run_expecting, scene, scratch, snapshot_names};
use std::collections::HashMap;
use std::path::Path;

/// How a stress run must end.
#[derive(Clone, Copy, Debug)]
enum Outcome {
    Finishes,
    /// Exit 3 on this quantity (the `particle N: <quantity>` of the message).
    Stops(&'static str),
}

struct Case {
    scene: &'static str,
    sets: &'static [&'static str],
    outcome: Outcome,
    /// Energy mode: the largest |E(t) - E(0)| / |E(0)| allowed.
    energy_tolerance: Option<f64>,
}

/// diagnostics.csv as columns.
fn columns(out: &Path) -> HashMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(out.join("diagnostics.csv")).expect("diagnostics.csv");
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().expect("header").split(',').map(String::from).collect();
    let mut cols: HashMap<String, Vec<f64>> = header.iter().map(|h| (h.clone(), Vec::new())).collect();
    for line in lines {
        for (name, value) in header.iter().zip(line.split(',')) {
            cols.get_mut(name).unwrap().push(value.parse().unwrap_or(f64::NAN));
        }
    }
    cols
}

/// The resolved scene the run recorded.
fn recorded_scene(out: &Path) -> toml::Table {
    let text = std::fs::read_to_string(out.join("scene.toml")).expect("scene.toml");
    text.parse().expect("scene.toml parses")
}

fn number(v: &toml::Value) -> f64 {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64)).unwrap()
}

/// Fluid particles below the wall's bottom row and over its extent, in one snapshot.
fn behind_wall(wall: &toml::Table, kind: &[u8], x: &ndarray::Array2<f64>) -> usize {
    let bottom = number(&wall["y"]) - (number(&wall["rows"]) - 1.0) * number(&wall["spacing"]);
    let range = |key: &str| {
        wall.get(key)
            .and_then(|v| v.as_array())
            .map(|a| (number(&a[0]), number(&a[1])))
    };
    let (x0, x1) = range("x").unwrap();
    let z = range("z");
    (0..kind.len())
        .filter(|&i| {
            let over_z = match z {
                Some((z0, z1)) if x.ncols() == 3 => x[[i, 2]] >= z0 && x[[i, 2]] <= z1,
                _ => true,
            };
            kind[i] == 0 && x[[i, 0]] >= x0 && x[[i, 0]] <= x1 && over_z && x[[i, 1]] < bottom
        })
        .count()
}

/// Every criterion on one finished or stopped run; returns its error line.
fn check_run(case: &Case, ranks: usize, out: &Path, stderr: &str) -> String {
    let label = format!("{} on {ranks} rank(s)", case.scene);
    assert!(!stderr.contains("panicked"), "{label}: a panic: {stderr}");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    let status = std::fs::read_to_string(out.join("run-status")).expect("run-status");
    match case.outcome {
        Outcome::Finishes => {
            assert!(errors.is_empty(), "{label}: {errors:?}");
            assert_eq!(status.trim(), "0 finished", "{label}");
        }
        Outcome::Stops(quantity) => {
            assert_eq!(errors.len(), 1, "{label}: one error line: {stderr}");
            let line = errors[0];
            assert!(
                line.contains("the run became unstable at step") && line.contains(&format!(": {quantity} ")),
                "{label}: expected a stop on {quantity}: {line}"
            );
            assert!(status.starts_with("3 unstable:"), "{label}: run-status {status}");
            // The last good state it names exists.
            let snap = line
                .split("written to ")
                .nth(1)
                .expect("names the last good state")
                .trim();
            assert!(out.join(snap).exists(), "{label}: {snap} missing");
        }
    }
    let scene = recorded_scene(out);
    let b = scene["material"].get("b").map(number).unwrap_or(0.5);
    let d = columns(out);
    for (name, values) in &d {
        // Spread, apex and bottom are +-inf when no particle is attached (a gas).
        if !["spread_diameter", "apex_height", "bottom_height"].contains(&name.as_str()) {
            assert!(values.iter().all(|v| v.is_finite()), "{label}: {name} not finite");
        }
    }
    let rho_max = d["max_density"].iter().cloned().fold(f64::MIN, f64::max);
    assert!(rho_max < 1.0 / b, "{label}: max density {rho_max} reached 1/b");
    // Count: fluid plus excluded constant in every row, every id once in every snapshot.
    let total: Vec<f64> = d["n_fluid"].iter().zip(&d["n_excluded"]).map(|(f, e)| f + e).collect();
    assert!(
        total.iter().all(|&n| n == total[0]),
        "{label}: fluid + excluded changed: {:?}",
        total
    );
    let names = snapshot_names(out);
    assert!(!names.is_empty(), "{label}: no snapshot");
    let mut rows = None;
    for name in &names {
        let file = hdf5::File::open(out.join("snapshots").join(name)).expect("snapshot opens");
        let ids = file.dataset("particles/id").unwrap().read_raw::<u64>().unwrap();
        let kind = file.dataset("particles/kind").unwrap().read_raw::<u8>().unwrap();
        let x = file.dataset("particles/position").unwrap().read_2d::<f64>().unwrap();
        let mut sorted = ids.clone();
        sorted.sort_unstable();
        assert!(
            sorted.iter().enumerate().all(|(k, &id)| id == k as u64),
            "{label}: {name}: ids are not 0..N once each"
        );
        assert_eq!(
            *rows.get_or_insert(ids.len()),
            ids.len(),
            "{label}: {name}: row count changed"
        );
        if let Some(wall) = scene.get("wall").and_then(|w| w.as_table()) {
            assert_eq!(
                behind_wall(wall, &kind, &x),
                0,
                "{label}: {name}: fluid behind the wall"
            );
        }
    }
    // Momentum without external forces: rounding only.
    if !scene.contains_key("wall") && !scene.contains_key("gravity") {
        let mass = number(&scene["material"]["mass"]) * d["n_fluid"][0];
        let ke_max = d["kinetic_energy"].iter().cloned().fold(0.0, f64::max);
        let scale = (2.0 * mass * ke_max).sqrt();
        let axes: Vec<&str> = ["momentum_x", "momentum_y", "momentum_z"]
            .into_iter()
            .filter(|k| d.contains_key(*k))
            .collect();
        let drift = (0..d["step"].len())
            .map(|r| axes.iter().map(|k| (d[*k][r] - d[*k][0]).powi(2)).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        eprintln!("{label}: momentum drift {drift:.3e} (scale {scale:.3e})");
        assert!(
            drift <= 1e-10 * scale,
            "{label}: momentum drifted by {drift:.3e} of {scale:.3e}"
        );
    }
    // The energy budget in energy mode.
    if let Some(tolerance) = case.energy_tolerance {
        assert!(
            !scene.contains_key("thermostat"),
            "{label}: energy tolerance on an isothermal scene"
        );
        let budget: Vec<f64> = d["total_energy"]
            .iter()
            .zip(&d["excluded_energy"])
            .map(|(e, x)| e + x)
            .collect();
        let worst = budget.iter().map(|e| (e - budget[0]).abs()).fold(0.0, f64::max) / budget[0].abs();
        eprintln!("{label}: energy budget error {worst:.3e} (tolerance {tolerance:.1e})");
        assert!(
            worst <= tolerance,
            "{label}: energy budget off by {worst:.3e} > {tolerance:.1e}"
        );
    }
    errors.first().map(|s| s.to_string()).unwrap_or_default()
}

/// Run a case on 1 and 2 ranks; both must meet every criterion and agree bit
/// for bit. Returns both output directories and the 1-rank stderr.
fn stress(name: &str, case: &Case) -> (std::path::PathBuf, std::path::PathBuf, String) {
    let code = match case.outcome {
        Outcome::Finishes => 0,
        Outcome::Stops(_) => 3,
    };
    let scene_file = scene(&format!("stress/{}", case.scene));
    let one = scratch("stress", &format!("{name}-1"));
    let two = scratch("stress", &format!("{name}-2"));
    let err1 = run_expecting(1, &scene_file, case.sets, &one, &[], code);
    let err2 = run_expecting(2, &scene_file, case.sets, &two, &[], code);
    let line1 = check_run(case, 1, &one, &err1);
    let line2 = check_run(case, 2, &two, &err2);
    assert_eq!(line1, line2, "{name}: the error differs between 1 and 2 ranks");
    let csv = |dir: &Path| std::fs::read(dir.join("diagnostics.csv")).unwrap();
    assert!(
        csv(&one) == csv(&two),
        "{name}: diagnostics.csv differs between 1 and 2 ranks"
    );
    (one, two, err1)
}

fn clean(dirs: (std::path::PathBuf, std::path::PathBuf, String)) {
    let _ = std::fs::remove_dir_all(dirs.0);
    let _ = std::fs::remove_dir_all(dirs.1);
}

// ---- impacts: beyond the speed the resolution allows they stop at contact ----

#[test]
fn impact_at_2_m_s_stops_at_the_density_pole() {
    let case = Case {
        scene: "impact-2ms.toml",
        sets: &[],
        outcome: Outcome::Stops("density"),
        energy_tolerance: None,
    };
    let dirs = stress("impact-2ms", &case);
    // Warned before it ran: faster than the measured limit for its size.
    assert!(
        dirs.2.contains("meets the wall at speed"),
        "no speed warning: {}",
        dirs.2
    );
    clean(dirs);
}

#[test]
fn contact_speed_limit_interpolates_the_measured_table() {
    use dropmpi::run::{contact_speed_limit, CONTACT_SPEED_LIMITS};
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    for (d, u) in CONTACT_SPEED_LIMITS {
        assert!(
            close(contact_speed_limit(d), u),
            "D {d}: {} against {u}",
            contact_speed_limit(d)
        );
    }
    // Held at the ends, falling in between.
    assert!(close(contact_speed_limit(5.0), CONTACT_SPEED_LIMITS[0].1));
    assert!(close(contact_speed_limit(1e4), CONTACT_SPEED_LIMITS[3].1));
    let mid = contact_speed_limit(56.0);
    assert!(
        mid < CONTACT_SPEED_LIMITS[1].1 && mid > CONTACT_SPEED_LIMITS[2].1,
        "{mid}"
    );
}

#[test]
fn impact_at_4_m_s_stops_at_the_density_pole() {
    let case = Case {
        scene: "impact-4ms.toml",
        sets: &[],
        outcome: Outcome::Stops("density"),
        energy_tolerance: None,
    };
    clean(stress("impact-4ms", &case));
}

#[test]
fn impact_at_8_m_s_stops_at_the_density_pole() {
    let case = Case {
        scene: "impact-8ms.toml",
        sets: &[],
        outcome: Outcome::Stops("density"),
        energy_tolerance: None,
    };
    clean(stress("impact-8ms", &case));
}

#[test]
fn impact_below_the_speed_limit_passes_contact() {
    // 0.8 m/s is the fastest of scripts/stability.sh's speeds this
    // resolution (D 39.6) survives; its density peaks at first contact
    // (step ~70, 0.13 ms), inside this run.
    let case = Case {
        scene: "impact-2ms.toml",
        sets: &["units.speed=\"0.8 m/s\"", "units.end=\"0.5 ms\""],
        outcome: Outcome::Finishes,
        energy_tolerance: None,
    };
    let dirs = stress("impact-0.8ms", &case);
    assert!(
        !dirs.2.contains("meets the wall at speed"),
        "a warning below the limit: {}",
        dirs.2
    );
    clean(dirs);
}

#[test]
fn impact_3d_at_2_m_s_stops_at_the_density_pole() {
    let case = Case {
        scene: "impact3d-2ms.toml",
        sets: &[],
        outcome: Outcome::Stops("density"),
        energy_tolerance: None,
    };
    clean(stress("impact3d-2ms", &case));
}

#[test]
fn drop_hitting_the_wall_at_the_domain_edge_is_excluded_not_lost() {
    let case = Case {
        scene: "wall-edge.toml",
        sets: &[],
        outcome: Outcome::Finishes,
        energy_tolerance: None,
    };
    let dirs = stress("wall-edge", &case);
    // The film does leave the box on that side (else this tests nothing).
    let d = columns(&dirs.0);
    let excluded = *d["n_excluded"].last().unwrap();
    assert!(excluded > 0.0, "no particle left the box");
    clean(dirs);
}

// ---- temperature, viscosity, lattice ----

#[test]
fn cold_block_at_t_0_25_holds_together() {
    let case = Case {
        scene: "cold.toml",
        sets: &["run.steps=3000"],
        outcome: Outcome::Finishes,
        energy_tolerance: None,
    };
    clean(stress("cold", &case));
}

#[test]
fn hot_block_at_t_0_9_stays_finite() {
    let case = Case {
        scene: "hot.toml",
        sets: &["run.steps=3000"],
        outcome: Outcome::Finishes,
        energy_tolerance: None,
    };
    clean(stress("hot", &case));
}

#[test]
fn lattice_near_the_spinodal_stops_at_the_density_pole() {
    let case = Case {
        scene: "spinodal.toml",
        sets: &[],
        outcome: Outcome::Stops("density"),
        energy_tolerance: None,
    };
    clean(stress("spinodal", &case));
}

#[test]
fn lattice_beyond_the_spinodal_is_refused() {
    let out = scratch("stress", "beyond-spinodal");
    let stderr = run_expecting(
        1,
        &scene("stress/spinodal.toml"),
        &["drop.0.spacing=0.83"],
        &out,
        &[],
        2,
    );
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "{stderr}");
    assert!(
        errors[0].contains("drop.0.spacing") && errors[0].contains("liquid window"),
        "{stderr}"
    );
    assert!(
        !out.join("diagnostics.csv").exists(),
        "output written for a refused scene"
    );
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn inviscid_isothermal_coalescence_stays_finite() {
    let case = Case {
        scene: "inviscid.toml",
        sets: &["run.steps=5000"],
        outcome: Outcome::Finishes,
        energy_tolerance: None,
    };
    clean(stress("inviscid", &case));
}

#[test]
fn inviscid_energy_mode_stops_when_a_particle_cools_to_zero() {
    // Measured: 3.6e-7 up to the stop at step 373.
    let case = Case {
        scene: "inviscid-energy.toml",
        sets: &[],
        outcome: Outcome::Stops("temperature"),
        energy_tolerance: Some(1e-6),
    };
    clean(stress("inviscid-energy", &case));
}

// ---- time step, many drops, long run ----

#[test]
fn adaptive_dt_started_at_twice_the_stable_step_adapts() {
    let case = Case {
        scene: "adaptive-2x.toml",
        sets: &["run.steps=2000"],
        outcome: Outcome::Finishes,
        // Measured: 1.2e-4 (the splash heats the drops through viscosity).
        energy_tolerance: Some(5e-4),
    };
    let dirs = stress("adaptive-2x", &case);
    // The scene asks for dt 0.115, twice the limit 0.0575 of its initial
    // state: the very first step must already be at or below the limit.
    let d = columns(&dirs.0);
    assert!(d["dt"][0] <= 0.0575, "first dt {} not adapted", d["dt"][0]);
    assert!(d["dt"].iter().all(|&dt| dt <= 0.0575), "a later dt above the limit");
    clean(dirs);
}

#[test]
fn eight_drops_colliding_conserve_momentum_and_energy() {
    let case = Case {
        scene: "eight-drops.toml",
        sets: &["run.steps=5000"],
        outcome: Outcome::Finishes,
        // Measured: 4.6e-4, 2.8 % of the initial kinetic energy (adaptive dt
        // up to 0.02 through the collision; docs/stability.md has dt/2).
        energy_tolerance: Some(1e-3),
    };
    clean(stress("eight-drops", &case));
}

#[test]
fn long_run_keeps_momentum_and_energy() {
    // 10^4 steps here; STRESS_LONG=1 runs the scene's 10^5.
    let long = std::env::var("STRESS_LONG").is_ok_and(|v| v == "1");
    let case = Case {
        scene: "long.toml",
        sets: if long { &[] } else { &["run.steps=10000"] },
        outcome: Outcome::Finishes,
        energy_tolerance: Some(1e-7),
    };
    clean(stress("long", &case));
}
