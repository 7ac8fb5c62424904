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
//! With `support::RELAX_CACHE` on, each distinct drop is relaxed once per
//! test binary (the impacts share their D 39.6 drop).

use dropmpi::analysis::{analyse_dir, Options};
use std::path::Path;

use crate::support::{self, run_expecting, scene, scratch, solver};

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
    // The criteria themselves are the analysis's (src/analysis/checks.rs,
    // budget.rs): the same code `dropmpi analyse` and scripts/stability.sh use.
    let analysis = analyse_dir(out, &Options::default()).unwrap_or_else(|e| panic!("{label}: {e}"));
    let checks = &analysis.checks;
    let budget = analysis.budget.as_ref().expect("diagnostics.csv rows");
    assert!(budget.finite && checks.finite, "{label}: a value is not finite");
    let rho_max = budget.max_density.max(checks.max_density);
    assert!(rho_max < checks.pole, "{label}: max density {rho_max} reached 1/b");
    assert!(budget.count_conserved, "{label}: fluid + excluded changed");
    assert!(checks.ids_once, "{label}: ids are not 0..N once each in some snapshot");
    assert!(checks.rows_constant, "{label}: the row count changed");
    assert_eq!(checks.behind_wall_max, 0, "{label}: fluid behind the wall");
    // Momentum without external forces: rounding only.
    if let Some(rel) = budget.momentum_rel {
        eprintln!("{label}: momentum drift {rel:.3e} of the scale");
        assert!(rel <= 1e-10, "{label}: momentum drifted by {rel:.3e} of the scale");
    }
    // The energy budget in energy mode.
    if let Some(tolerance) = case.energy_tolerance {
        let worst = budget
            .energy_rel
            .unwrap_or_else(|| panic!("{label}: energy tolerance on an isothermal scene"));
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
    let sets = support::whole_run_sets(&scene_file, case.sets);
    let err1 = run_expecting(1, &scene_file, &sets, &one, &[], code);
    let err2 = run_expecting(2, &scene_file, &sets, &two, &[], code);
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
    use solver::{contact_speed_limit, contact_speed_limits};
    let table = contact_speed_limits();
    assert_eq!(
        table.len(),
        4,
        "the table of src/setup/contact_speed_limits.csv: {table:?}"
    );
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    for &(d, u) in table {
        assert!(
            close(contact_speed_limit(d), u),
            "D {d}: {} against {u}",
            contact_speed_limit(d)
        );
    }
    // Held at the ends, falling in between.
    assert!(close(contact_speed_limit(5.0), table[0].1));
    assert!(close(contact_speed_limit(1e4), table[3].1));
    let mid = contact_speed_limit(56.0);
    assert!(mid < table[1].1 && mid > table[2].1, "{mid}");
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
    let d = support::diagnostics(&dirs.0);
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
    let d = support::diagnostics(&dirs.0);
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
