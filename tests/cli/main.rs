//! The command-line room (src/main.rs): bad input gets one clear line and
//! exit 2 with no output written; `--set` overrides; `check` refuses the
//! paper's wall with its barrier; an I/O error on one of two ranks ends the
//! job; `--version` names the commit. (Whole runs: tests/run; one rank
//! against several: tests/parallel.)

#[path = "../support/mod.rs"]
mod support;

use std::path::Path;
use std::process::Output;
use support::{scene_text, DROP};

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> std::path::PathBuf {
    support::scratch("cli", name)
}

fn run(args: &[&str]) -> Output {
    support::dropmpi(args)
}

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
fn zero_threads() {
    let line = expect_bad("threads", DROP, "decomposition.threads", &["--threads", "0"]);
    assert!(line.contains("from 1 to"), "{line}");
}

#[test]
fn slabs_per_column_that_does_not_divide_the_ranks() {
    let line = expect_bad(
        "per-column",
        DROP,
        "decomposition.slabs_per_column",
        &["--set", "decomposition.slabs_per_column=3"],
    );
    assert!(line.contains("3 slabs per column do not divide the 1 ranks"), "{line}");
}

#[test]
fn second_axis_equal_to_the_split_axis() {
    let line = expect_bad(
        "second-axis",
        DROP,
        "decomposition.second_axis",
        &["--set", "decomposition.second_axis=\"x\""],
    );
    assert!(line.contains("\"x\" is the split_axis of a 2D scene"), "{line}");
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
    let result = run(&["check", &support::scene("impact-paper.toml")]);
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(2), "{stderr}");
    // docs/model.md §24: barrier 1.46 per particle against 0.5 U^2 = 2.05 (plus the fall).
    assert!(stderr.contains("barrier 1.456"), "{stderr}");
    assert!(stderr.contains("kinetic energy per particle 2.1"), "{stderr}");
}

/// An I/O error on one rank ends the whole job with a non-zero exit, never a
/// hang (`timeout` turns a hang into exit 124, which fails the test).
#[test]
fn io_error_with_two_ranks_ends_the_job() {
    let result = support::output(&mut support::command(
        2,
        &support::scene("formation.toml"),
        &["run.steps=5"],
        Path::new("/proc/dropmpi-cannot-write-here"),
        &[],
    ));
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cannot create"), "{stderr}");
}

#[test]
fn version_names_the_commit() {
    let out = run(&["--version"]);
    assert_eq!(out.status.code(), Some(0));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout.trim();
    let prefix = format!("dropmpi {} (commit ", env!("CARGO_PKG_VERSION"));
    assert!(line.starts_with(&prefix) && line.ends_with(')'), "{line}");
    let commit = &line[prefix.len()..line.len() - 1];
    assert!(support::commit_ok(commit), "{line}");
}

/// `--help`, `--version`, `check`, `verify` and `analyse` work where MPI
/// cannot start (a login node): a PMI environment pointing at no process
/// manager makes MPI_Init fail, as the run below shows, and the other
/// commands never call it. Open MPI ignores `PMI_*` (a run there starts as
/// a singleton); a point-to-point layer it cannot find (`OMPI_MCA_pml`,
/// which MPICH ignores) makes its MPI_Init fail instead.
#[test]
fn commands_other_than_a_run_need_no_mpi() {
    let dir = scratch("no_mpi");
    let scene = dir.join("scene.toml");
    let out = dir.join("out");
    std::fs::write(&scene, scene_text(&out, DROP)).unwrap();
    let no_mpi = |args: &[&str]| {
        std::process::Command::new(support::BIN)
            .args(args)
            .env("RUST_LOG", "warn")
            .env("PMI_FD", "77")
            .env("PMI_RANK", "0")
            .env("PMI_SIZE", "1")
            .env("OMPI_MCA_pml", "none-such")
            .output()
            .unwrap()
    };
    let scene_arg = scene.to_str().unwrap();
    let out_arg = out.to_str().unwrap();
    // A normal run first, for files to verify and analyse.
    let made = run(&[scene_arg, "--output", out_arg]);
    assert_eq!(made.status.code(), Some(0), "{}", String::from_utf8_lossy(&made.stderr));
    let snapshot = out.join("snapshots").join("snap_00000000.h5");
    let snapshot_arg = snapshot.to_str().unwrap();
    for args in [
        vec!["--help"],
        vec!["--version"],
        vec!["check", scene_arg],
        vec!["verify", snapshot_arg],
        vec!["analyse", out_arg],
    ] {
        let result = no_mpi(&args);
        assert_eq!(
            result.status.code(),
            Some(0),
            "{args:?}: {}",
            String::from_utf8_lossy(&result.stderr)
        );
        assert!(!result.stdout.is_empty(), "{args:?} printed nothing");
    }
    // The control: a run in the same environment needs MPI and cannot start.
    let second = dir.join("out2");
    let result = no_mpi(&[scene_arg, "--output", second.to_str().unwrap()]);
    assert_ne!(result.status.code(), Some(0), "a run started without MPI");
}

/// `check --cores C` ends with the layout line the batch scripts read
/// (scripts/cluster/layout.sh): a split of exactly C cores, with the
/// model's efficiency at the start and, with a domain box, spread across
/// it (which split wins is the model's: `src/scaling/advice.rs` tests it).
/// `--cores` without `check` is refused.
#[test]
fn check_suggests_ranks_and_threads_for_a_core_count() {
    let dir = scratch("layout");
    let scene = dir.join("scene.toml");
    let body = format!("{DROP}[domain]\nmin = [-20.0, -20.0]\nmax = [20.0, 20.0]\n");
    std::fs::write(&scene, scene_text(&dir.join("out"), &body)).unwrap();
    for cores in [1, 8, 12] {
        let out = run(&["check", scene.to_str().unwrap(), "--cores", &cores.to_string()]);
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        let stdout = String::from_utf8_lossy(&out.stdout);
        let last = stdout.lines().last().unwrap_or_default();
        let prefix = format!("layout for {cores} cores: ");
        let split = last.strip_prefix(&prefix).unwrap_or_else(|| panic!("{stdout}"));
        let numbers: Vec<usize> = split
            .split(", as ")
            .next()
            .unwrap()
            .split(" ranks x ")
            .map(|n| n.trim_end_matches(" threads").parse().unwrap())
            .collect();
        assert_eq!(numbers.len(), 2, "{last}");
        assert_eq!(numbers[0] * numbers[1], cores, "{last}");
        // The grid of the ranks, as the key that asks for it.
        let per_column: usize = last
            .split("(decomposition.slabs_per_column = ")
            .nth(1)
            .and_then(|rest| rest.split(';').next())
            .and_then(|k| k.parse().ok())
            .unwrap_or_else(|| panic!("{last}"));
        assert_eq!(numbers[0] % per_column, 0, "{last}");
        // The box is 40 wide; the drop's start is narrower, and the film
        // on the wall is thinner along y.
        assert!(last.contains("; efficiency start ("), "{last}");
        assert!(last.contains("fluid particles over 40.0 x "), "{last}");
        if cores == 1 {
            assert!(
                last.contains("1 ranks x 1 threads, as 1 slabs across x") && last.contains(") 100 %"),
                "{last}"
            );
        }
    }
    for bad in ["0", "4097", "many"] {
        let refused = run(&["check", scene.to_str().unwrap(), "--cores", bad]);
        assert_eq!(refused.status.code(), Some(2), "--cores {bad}");
        let stderr = String::from_utf8_lossy(&refused.stderr);
        assert!(
            stderr.contains("--cores needs a whole number from 1 to 4096"),
            "{stderr}"
        );
    }
    let refused = run(&[scene.to_str().unwrap(), "--cores", "8"]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--cores goes with check"));
}
