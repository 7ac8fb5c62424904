//! The determinism contract (docs/parallel.md): the files of `mpirun -n 1` and
//! `mpirun -n k` are identical bit for bit, k = 2, 3, 4 (oversubscribed on a
//! 2-core machine, which is slow but correct). Snapshots are compared with
//! plain `h5diff` (global-id rows), diagnostics.csv byte for byte.
//!
//! Each case is a few hundred steps of a shipped scene, shortened by `--set`;
//! the formation cases share one run per rank count (`formation`).

#[path = "../support/mod.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use support::{h5_same, run_expecting, scene, snapshot_names, Snapshot};

fn scratch(name: &str) -> PathBuf {
    support::scratch("parallel", name)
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
    run_expecting(1, &scene(scene_file), sets, &serial, &[], 0);
    for &k in ranks {
        let out = dir.join(format!("n{k}"));
        run_expecting(k, &scene(scene_file), sets, &out, &[], 0);
        assert_identical(&serial, &out, &format!("{name}, 1 vs {k} ranks"));
    }
    serial
}

/// The formation block, flying at (3, 1) while it rounds, for 300 steps,
/// with the slab faces moved every 10 steps and no skin (lists rebuilt and
/// particles migrated every step): one run per rank count, made once per
/// test binary and shared by the formation cases below.
const FORMATION: &[&str] = &[
    "run.steps=300",
    "drop.0.velocity=[3.0,1.0]",
    "decomposition.rebalance_every=10",
    "decomposition.skin=0.0",
    "output.snapshot_every=100",
];

/// The shared formation run on `ranks` ranks: its output directory and the
/// root's report (logged at info level).
fn formation(ranks: usize) -> &'static (PathBuf, String) {
    static RUNS: [OnceLock<(PathBuf, String)>; 5] = [
        OnceLock::new(),
        OnceLock::new(),
        OnceLock::new(),
        OnceLock::new(),
        OnceLock::new(),
    ];
    RUNS[ranks].get_or_init(|| {
        let out = scratch(&format!("formation-n{ranks}")).join("out");
        let mut cmd = support::command(ranks, &scene("formation.toml"), FORMATION, &out, &[]);
        let report = support::assert_success(&support::output(cmd.env("RUST_LOG", "info")));
        (out, report)
    })
}

#[test]
fn formation_is_identical_on_1_to_4_ranks() {
    let serial = &formation(1).0;
    for k in [2, 3, 4] {
        assert_identical(serial, &formation(k).0, &format!("formation, 1 vs {k} ranks"));
    }
}

/// Particle shifting (`[shifting]`): owned particles move after the closing
/// kick, and the diagnostics between steps read the ghosts' positions, so
/// the halo is refreshed after the shift. The formation run's settings
/// (faces moved every 10 steps, lists rebuilt every step).
#[test]
fn formation_with_shifting_is_identical_on_1_and_2_ranks() {
    let sets: Vec<&str> = FORMATION.iter().copied().chain(["shifting.coefficient=0.01"]).collect();
    check_contract("shifting", "formation.toml", &sets, &[2]);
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

/// Pair noise (physics/pair_noise.rs): its random numbers are keyed by
/// (seed, step, pair ids), so the formation block with noise, moving faces
/// and no skin gives the same bits on 1, 2 and 3 ranks; and the noise acts
/// (the last snapshot differs from the run without it).
#[test]
fn pair_noise_is_identical_on_1_to_3_ranks() {
    let mut sets = FORMATION.to_vec();
    sets.push("pair_noise.temperature=0.02");
    let serial = check_contract("noise", "formation.toml", &sets, &[2, 3]);
    let quiet = &formation(1).0;
    let last = snapshot_names(quiet).pop().unwrap();
    let with = Snapshot::open(&serial.join("snapshots").join(&last)).rows("velocity");
    let without = Snapshot::open(&quiet.join("snapshots").join(&last)).rows("velocity");
    let change = (&with - &without).iter().fold(0.0f64, |m, d| m.max(d.abs()));
    assert!(change > 1e-3, "the noise changed the velocities by only {change:.3e}");
}

/// The small 3D impact of the cases below: a D 10 drop on a 20 x 20 wall for t = 1.
const SMALL_3D_IMPACT: &[&str] = &[
    "drop.0.diameter=10.0",
    "relax.steps=50",
    "wall.x=[-10.0,10.0]",
    "wall.z=[-10.0,10.0]",
    "run.end_time=1.0",
    "output.snapshot_every=20",
    "decomposition.rebalance_every=20",
];

/// A small 3D impact: slabs across x with a 3D wall.
#[test]
fn small_3d_impact_is_identical_on_1_to_4_ranks() {
    check_contract("impact3d", "impact3d.toml", SMALL_3D_IMPACT, &[2, 3, 4]);
}

/// Slabs on two axes (`decomposition.slabs_per_column`, src/domain/grid.rs)
/// keep the contract: the formation block crossing every box while the
/// faces move every 10 steps and particles migrate every step, on 4 ranks
/// as 2 columns across x of 2 slabs across y, and as 1 column of 4 slabs
/// across y; the small 3D impact on 4 ranks x 2 threads as 2 x 2 (x, then
/// z). Each run's log must say it ran the grid asked for.
#[test]
fn slabs_on_two_axes_keep_the_contract() {
    let dir = scratch("grid");
    let cases: [(&str, &str, &[&str], &str, &str); 3] = [
        (
            "formation-2x2",
            "formation.toml",
            FORMATION,
            "0",
            "2 x 2 grid (2 column(s) across x, each cut into 2 slabs across y)",
        ),
        (
            "formation-1x4",
            "formation.toml",
            FORMATION,
            "4",
            "1 x 4 grid (1 column(s) across x, each cut into 4 slabs across y)",
        ),
        (
            "impact3d-2x2",
            "impact3d.toml",
            SMALL_3D_IMPACT,
            "2",
            "2 x 2 grid (2 column(s) across x, each cut into 2 slabs across z)",
        ),
    ];
    let impact_serial = dir.join("impact3d-n1");
    run_expecting(1, &scene("impact3d.toml"), SMALL_3D_IMPACT, &impact_serial, &[], 0);
    for (name, scene_file, base, per_column, expected) in cases {
        let out = dir.join(name);
        let per = format!("decomposition.slabs_per_column={per_column}");
        let sets: Vec<&str> = base.iter().copied().chain([per.as_str()]).collect();
        let threads: &[&str] = if name.starts_with("impact") {
            &["--threads", "2"]
        } else {
            &[]
        };
        let mut cmd = support::command(4, &scene(scene_file), &sets, &out, threads);
        let report = support::assert_success(&support::output(cmd.env("RUST_LOG", "info")));
        assert!(
            report.contains(expected),
            "{name}: no \"{expected}\" in the log:\n{report}"
        );
        let serial = if name.starts_with("impact") {
            impact_serial.clone()
        } else {
            formation(1).0.clone()
        };
        assert_identical(&serial, &out, &format!("{name}: 1 rank vs 4 ranks"));
    }
    // A slabs_per_column that does not divide the rank count: one line, no output.
    let refused = dir.join("refused");
    let mut cmd = support::command(
        4,
        &scene("formation.toml"),
        &["run.steps=10", "decomposition.slabs_per_column=3"],
        &refused,
        &[],
    );
    let o = support::output(&mut cmd);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{stderr}");
    assert!(
        stderr.contains("decomposition.slabs_per_column")
            && stderr.contains("3 slabs per column do not divide the 4 ranks"),
        "{stderr}"
    );
    assert!(!refused.exists(), "the refused run wrote {}", refused.display());
}

/// Faces that move often while a fast drop crosses every slab: the results
/// still do not depend on the rank count, and migration keeps every particle
/// exactly once (the id column of the last snapshot is 0..N, each once).
#[test]
fn rebalancing_with_a_drop_crossing_every_slab_keeps_the_contract() {
    let serial = &formation(1).0;
    let last = snapshot_names(serial).pop().unwrap();
    for ranks in [2, 3, 4] {
        let out = &formation(ranks).0;
        assert_identical(serial, out, &format!("rebalance, 1 vs {ranks} ranks"));
        let file = Snapshot::open(&out.join("snapshots").join(&last));
        let ids = file.column::<u64>("id").to_vec();
        let expected: Vec<u64> = (0..400).collect();
        assert_eq!(ids, expected, "{ranks} ranks: the id column");
        let x = file.rows("position");
        let mean_x = x.column(0).sum() / 400.0;
        // 300 steps of dt 0.01 at speed 3: the block moved about 9 units,
        // across the faces that started at its middle.
        assert!(mean_x > 5.0, "{ranks} ranks: the drop moved to x = {mean_x}");
    }
}

/// Exchanges go point to point to the halo partners (the default), and a
/// migration after the faces moved takes the all-to-all when it must;
/// `decomposition.exchange = "all_to_all"` uses it always. Both keep the
/// bits, on the formation run whose faces move every 10 steps across a
/// drop that crosses every slab.
#[test]
fn partner_and_all_to_all_exchanges_give_the_same_bits() {
    let report = &formation(4).1;
    let line = report
        .lines()
        .find(|l| l.contains("exchanges: partners"))
        .unwrap_or_else(|| panic!("no exchange line: {report}"));
    let count = |what: &str| -> u64 {
        line.split(what)
            .next()
            .unwrap()
            .rsplit(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    // A migration every step (no skin): to the partners, but the first
    // (from the id blocks the set-up hands in) goes to any rank.
    let (to_partners, to_all) = (count(" to the partners"), count(" all-to-all"));
    assert!(
        to_partners >= 290 && to_all >= 1 && to_partners + to_all >= 300,
        "{line}"
    );
    let dir = scratch("all-to-all");
    let out = dir.join("n4");
    let sets: Vec<&str> = FORMATION
        .iter()
        .copied()
        .chain(["decomposition.exchange=\"all_to_all\""])
        .collect();
    let mut cmd = support::command(4, &scene("formation.toml"), &sets, &out, &[]);
    let all = support::assert_success(&support::output(cmd.env("RUST_LOG", "info")));
    assert!(all.contains("migrations 0 to the partners"), "{all}");
    assert_identical(&formation(1).0, &out, "formation, 1 rank vs 4 ranks all-to-all");
}

/// Without a skin the list is rebuilt and the particles migrate every step;
/// the contract holds there too.
#[test]
fn rebuild_every_step_keeps_the_contract() {
    for ranks in [1, 3] {
        let report = &formation(ranks).1;
        assert!(
            report.contains("neighbour lists rebuilt 300 times in 300 steps"),
            "{ranks} rank(s): {report}"
        );
    }
    assert_identical(&formation(1).0, &formation(3).0, "noskin, 1 vs 3 ranks");
}

/// Particles that leave the box are excluded (`domain.escape = "exclude"`)
/// and later change rank when the faces move: their snapshot rows (density,
/// pressure, temperature) are the serial run's. The hot block's first
/// exclusions are at step 5419; before the fix, rows of excluded particles
/// that had moved to another rank read 0 there and kept their last values on
/// 1 rank, from step 9000 on.
#[test]
fn excluded_particles_that_change_rank_keep_the_contract() {
    let serial = check_contract(
        "excluded",
        "stress/hot.toml",
        &["output.snapshot_every=1000", "decomposition.rebalance_every=50"],
        &[2],
    );
    let log = std::fs::read_to_string(serial.join("diagnostics.csv")).unwrap();
    let header: Vec<&str> = log.lines().next().unwrap().split(',').collect();
    let column = header
        .iter()
        .position(|c| *c == "n_excluded")
        .expect("an n_excluded column");
    let last = log.lines().last().unwrap().split(',').nth(column).unwrap();
    assert!(
        last.parse::<f64>().unwrap() >= 8.0,
        "only {last} particles excluded: the case tests nothing"
    );
}

/// A state that goes bad on some rank stops every rank at the same step with
/// the same message (the failing particle with the lowest id), exit 3, and
/// the last good state they write together is the serial one; so does a
/// rank with threads.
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
    let expected = error_line(&run_expecting(1, &scene("formation.toml"), &sets, &serial, &[], 3));
    assert!(
        expected.contains("density") && expected.contains("last good state"),
        "{expected}"
    );
    for ranks in [2, 3] {
        let out = dir.join(format!("n{ranks}"));
        let line = error_line(&run_expecting(ranks, &scene("formation.toml"), &sets, &out, &[], 3));
        assert_eq!(line, expected, "{ranks} ranks");
        assert_identical(&serial, &out, &format!("failure, 1 vs {ranks} ranks"));
    }
    // Threads check their row blocks apart (`close_step`'s scan): the same
    // particle, message and last good state.
    let out = dir.join("n1-t3");
    let line = error_line(&run_expecting(
        1,
        &scene("formation.toml"),
        &sets,
        &out,
        &["--threads", "3"],
        3,
    ));
    assert_eq!(line, expected, "1 rank x 3 threads");
    assert_identical(&serial, &out, "failure, 1 thread vs 3");
}

/// Threads inside a rank (src/threads.rs) keep the contract: `--threads` 2
/// and 3, on 1 and 2 ranks, write the bits of 1 thread on 1 rank (all four
/// on the 2D impact, 1 x 3 and 2 x 2 on the others). The 2D
/// impact covers the wall, viscosity and the isothermal force rows;
/// coalescence covers energy mode and conduction (pass 2); the small 3D
/// impact the 3D rows.
#[test]
fn threads_1_2_3_on_1_and_2_ranks_are_identical() {
    let cases: [(&str, &str, &[&str]); 3] = [
        (
            "impact2d",
            "impact.toml",
            &["units.end=\"0.15 ms\"", "relax.steps=300", "output.snapshot_every=50"],
        ),
        (
            "coalescence",
            "coalescence.toml",
            &["run.steps=200", "relax.steps=100", "output.snapshot_every=50"],
        ),
        ("impact3d", "impact3d.toml", SMALL_3D_IMPACT),
    ];
    for (name, scene_file, sets) in cases {
        let dir = scratch(&format!("threads-{name}"));
        let serial = dir.join("n1-t1");
        run_expecting(1, &scene(scene_file), sets, &serial, &[], 0);
        // Every combination on the 2D impact; two on the others (suite time).
        let variants: &[(usize, usize)] = if name == "impact2d" {
            &[(1, 2), (1, 3), (2, 2), (2, 3)]
        } else {
            &[(1, 3), (2, 2)]
        };
        for &(ranks, threads) in variants {
            let out = dir.join(format!("n{ranks}-t{threads}"));
            let t = threads.to_string();
            run_expecting(ranks, &scene(scene_file), sets, &out, &["--threads", &t], 0);
            assert_identical(
                &serial,
                &out,
                &format!("{name}, 1 rank x 1 thread vs {ranks} x {threads}"),
            );
            let provenance = std::fs::read_to_string(out.join("provenance.toml")).unwrap();
            assert!(provenance.contains(&format!("threads = {threads}")), "{provenance}");
        }
    }
}
