//! The determinism contract (docs/parallel.md): the files of `mpirun -n 1` and
//! `mpirun -n k` are identical bit for bit, k = 2, 3, 4 (oversubscribed on a
//! 2-core machine, which is slow but correct). Snapshots are compared with
//! plain `h5diff` (global-id rows), diagnostics.csv byte for byte.
//!
//! Each case is a few hundred steps of a shipped scene, shortened by `--set`.

mod common;

use common::{h5_same, run_expecting as run_with, snapshot_names};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    common::scratch("parallel", name)
}

fn scene(name: &str) -> String {
    common::scene(name)
}

/// Run the scene on `ranks` ranks into `out`; the run must end normally
/// within the timeout (a hang fails the test).
fn run_on(ranks: usize, scene: &str, sets: &[&str], out: &Path) {
    run_with(ranks, scene, sets, out, &[], 0);
}

/// Run and require exit code `code`; returns stderr.
fn run_expecting(ranks: usize, scene: &str, sets: &[&str], out: &Path, code: i32) -> String {
    run_with(ranks, scene, sets, out, &[], code)
}

/// Every file of `b` is bit for bit the file of `a`: the same snapshots,
/// each without an `h5diff` difference, and the same diagnostics bytes.
fn assert_identical(a: &Path, b: &Path, label: &str) {
    let names = snapshot_names(a);
    assert!(names.len() >= 2, "{label}: only {names:?} written");
    assert_eq!(names, snapshot_names(b), "{label}: snapshot lists differ");
    for name in &names {
        if let Err(e) = h5_same(&a.join("snapshots").join(name), &b.join("snapshots").join(name)) {
            panic!("{label}: {e}");
        }
    }
    let csv_a = std::fs::read(a.join("diagnostics.csv")).unwrap();
    let csv_b = std::fs::read(b.join("diagnostics.csv")).unwrap();
    assert!(csv_a.len() > 200, "{label}: diagnostics.csv is nearly empty");
    assert!(csv_a == csv_b, "{label}: diagnostics.csv differs");
}

/// Run on 1 rank and on each of `ranks`, and compare every output.
fn check_contract(name: &str, scene_file: &str, sets: &[&str], ranks: &[usize]) -> PathBuf {
    let dir = scratch(name);
    let serial = dir.join("n1");
    run_on(1, &scene(scene_file), sets, &serial);
    for &k in ranks {
        let out = dir.join(format!("n{k}"));
        run_on(k, &scene(scene_file), sets, &out);
        assert_identical(&serial, &out, &format!("{name}, 1 vs {k} ranks"));
    }
    serial
}

#[test]
fn formation_is_identical_on_1_to_4_ranks() {
    check_contract(
        "formation",
        "formation.toml",
        &[
            "run.steps=300",
            "output.snapshot_every=100",
            "decomposition.rebalance_every=50",
        ],
        &[2, 3, 4],
    );
}

/// Energy mode with heat conduction: the heat flux Q is a third exchange.
#[test]
fn coalescence_is_identical_on_1_to_4_ranks() {
    check_contract(
        "coalescence",
        "coalescence.toml",
        &[
            "run.steps=200",
            "relax.steps=100",
            "output.snapshot_every=100",
            "decomposition.rebalance_every=50",
        ],
        &[2, 3, 4],
    );
}

/// The 2D impact scene (wall, gravity, viscosity, units), for its first
/// 0.15 ms (about 200 steps): the drop starts on the wall, so the wall acts.
#[test]
fn impact_2d_is_identical_on_1_to_4_ranks() {
    check_contract(
        "impact2d",
        "impact.toml",
        &["units.end=\"0.15 ms\"", "relax.steps=300", "output.snapshot_every=50"],
        &[2, 3, 4],
    );
}

/// A small 3D impact: slabs across x with a 3D wall.
#[test]
fn small_3d_impact_is_identical_on_1_to_4_ranks() {
    check_contract(
        "impact3d",
        "impact3d.toml",
        &[
            "drop.0.diameter=10.0",
            "relax.steps=50",
            "wall.x=[-10.0,10.0]",
            "wall.z=[-10.0,10.0]",
            "run.end_time=1.0",
            "output.snapshot_every=20",
            "decomposition.rebalance_every=20",
        ],
        &[2, 3, 4],
    );
}

/// Faces that move often while a fast drop crosses every slab: the results
/// still do not depend on the rank count, and migration keeps every particle
/// exactly once (the id column of the last snapshot is 0..N, each once).
#[test]
fn rebalancing_with_a_drop_crossing_every_slab_keeps_the_contract() {
    let serial = check_contract(
        "rebalance",
        "formation.toml",
        &[
            "run.steps=240",
            "drop.0.velocity=[3.0,0.0]",
            "decomposition.rebalance_every=10",
            "output.snapshot_every=80",
        ],
        &[2, 3, 4],
    );
    let last = snapshot_names(&serial).pop().unwrap();
    for ranks in ["n2", "n3", "n4"] {
        let path = serial.parent().unwrap().join(ranks).join("snapshots").join(&last);
        let file = hdf5::File::open(&path).unwrap();
        let ids = file.dataset("particles/id").unwrap().read_raw::<u64>().unwrap();
        let expected: Vec<u64> = (0..400).collect();
        assert_eq!(ids, expected, "{ranks}: the id column");
        let x = file.dataset("particles/position").unwrap().read_2d::<f64>().unwrap();
        let mean_x = x.column(0).sum() / 400.0;
        // 240 steps of dt 0.01 at speed 3: the block moved about 7 units,
        // across the faces that started at its middle.
        assert!(mean_x > 5.0, "{ranks}: the drop moved to x = {mean_x}");
    }
}

/// Without a skin the list is rebuilt and the particles migrate every step;
/// the contract holds there too.
#[test]
fn rebuild_every_step_keeps_the_contract() {
    check_contract(
        "noskin",
        "formation.toml",
        &[
            "run.steps=100",
            "drop.0.velocity=[2.0,1.0]",
            "decomposition.skin=0.0",
            "output.snapshot_every=50",
        ],
        &[3],
    );
}

/// A state that goes bad on some rank stops every rank at the same step with
/// the same message (the failing particle with the lowest id), exit 3, and
/// the last good state they write together is the serial one.
#[test]
fn a_failure_on_one_rank_stops_all_with_the_serial_message() {
    let dir = scratch("failure");
    // A large block at spacing 0.8 collapses and focuses into the density pole.
    let sets = ["drop.0.n=[44,44]", "run.steps=1000", "output.snapshot_every=100000"];
    let error_line = |stderr: &str| -> String {
        stderr
            .lines()
            .find(|l| l.starts_with("error:"))
            .unwrap_or_else(|| panic!("no error line in {stderr}"))
            .replace(&dir.display().to_string(), "DIR")
    };
    let serial = dir.join("n1");
    let expected = error_line(&run_expecting(1, &scene("formation.toml"), &sets, &serial, 3));
    assert!(
        expected.contains("density") && expected.contains("last good state"),
        "{expected}"
    );
    for ranks in [2, 3] {
        let out = dir.join(format!("n{ranks}"));
        let line = error_line(&run_expecting(ranks, &scene("formation.toml"), &sets, &out, 3));
        assert_eq!(line, expected, "{ranks} ranks");
        assert_identical(&serial, &out, &format!("failure, 1 vs {ranks} ranks"));
    }
}
