//! The set-up room (src/setup/) seen from whole runs: the checks that need
//! no relaxed drop refuse a scene before the relaxation starts, and a
//! relaxed drop read back from `relax.cache_dir` gives the bits of a run
//! that relaxed it.

use crate::support::{self, command, h5_same, scene, snapshot_names};

/// Run at log level info (the relaxation's lines) and require exit `code`; returns stderr.
fn run_logged(ranks: usize, scene: &str, sets: &[String], out: &std::path::Path, code: i32) -> String {
    let result = support::output(command(ranks, scene, sets, out, &[]).env("RUST_LOG", "info"));
    let stderr = String::from_utf8_lossy(&result.stderr).into_owned();
    assert_eq!(result.status.code(), Some(code), "{stderr}");
    stderr
}

fn strings(sets: &[&str]) -> Vec<String> {
    sets.iter().map(|s| s.to_string()).collect()
}

/// A relaxation this long would take hours: a refusal that comes back at
/// all (within the test's mpirun timeout) came before it.
const ENDLESS_RELAXATION: &str = "relax.steps=100000000";

#[test]
fn a_drop_inside_the_wall_is_refused_before_relaxing() {
    let out = support::scratch("setup", "inside-wall").join("out");
    let sets = strings(&[
        ENDLESS_RELAXATION,
        "drop.0.place=\"center\"",
        "drop.0.center=[0.0, 10.0]",
    ]);
    let stderr = run_logged(1, &scene("impact.toml"), &sets, &out, 2);
    assert!(
        stderr.contains("drop.0.center") && stderr.contains("its lattice (before relaxation)"),
        "{stderr}"
    );
    assert!(stderr.contains("liquid density at T0"), "logged at info: {stderr}");
    assert!(!stderr.contains("relaxed for"), "no drop was relaxed: {stderr}");
    assert!(!out.exists(), "nothing written");
}

#[test]
fn a_box_too_small_for_the_drop_is_refused_before_relaxing() {
    let out = support::scratch("setup", "small-box").join("out");
    let sets = strings(&[ENDLESS_RELAXATION, "domain.max=[20.0, 700.0]"]);
    let stderr = run_logged(1, &scene("impact.toml"), &sets, &out, 2);
    assert!(
        stderr.contains("domain: drop 0's lattice (before relaxation) reaches outside the domain box"),
        "{stderr}"
    );
    assert!(stderr.contains("liquid density at T0"), "logged at info: {stderr}");
    assert!(!stderr.contains("relaxed for"), "no drop was relaxed: {stderr}");
    assert!(!out.exists(), "nothing written");
}

/// The first run relaxes and stores the drop, the second reads it back (on
/// another rank count) and ends with the first run's bits.
#[test]
fn a_cached_relaxed_drop_gives_the_bits_of_a_fresh_relaxation() {
    let dir = support::scratch("setup", "cache");
    let cache = dir.join("cache");
    let sets = [
        "relax.steps=300".to_string(),
        "run.steps=100".to_string(),
        "output.snapshot_every=50".to_string(),
        format!("relax.cache_dir=\"{}\"", cache.display()),
    ];
    let fresh = dir.join("fresh");
    let stderr = run_logged(1, &scene("coalescence.toml"), &sets, &fresh, 0);
    assert!(stderr.contains("relaxed for 300 steps"), "{stderr}");
    let stored: Vec<_> = std::fs::read_dir(&cache).unwrap().collect();
    assert_eq!(stored.len(), 1, "one file for the two equal drops");
    let cached = dir.join("cached");
    let stderr = run_logged(2, &scene("coalescence.toml"), &sets, &cached, 0);
    assert!(stderr.contains("relaxed drop read from"), "{stderr}");
    let names = snapshot_names(&fresh);
    assert_eq!(names.iter().filter(|n| n.ends_with(".h5")).count(), 3);
    for name in names.iter().filter(|n| n.ends_with(".h5")) {
        let (a, b) = (fresh.join("snapshots").join(name), cached.join("snapshots").join(name));
        if let Err(e) = h5_same(&a, &b) {
            panic!("{e}");
        }
    }
    let csv = |d: &std::path::Path| std::fs::read_to_string(d.join("diagnostics.csv")).unwrap();
    assert_eq!(csv(&fresh), csv(&cached));
}

/// The start-up is distributed (src/setup/part.rs): each rank generates,
/// relaxes, places and checks its id block of every drop. A refusal is
/// the same line on 1 and 3 ranks (the lowest-index particle that fails,
/// found over all ranks), before the relaxation, both for a lattice in the
/// wall and one outside the box, and without a relaxation for a drop within
/// the wall's core range; and a relaxed drop stored by 3 ranks
/// (each appends its block in rank order) is the file 1 rank stores.
#[test]
fn the_distributed_start_refuses_and_stores_as_one_process_does() {
    let dir = support::scratch("setup", "distributed");
    let error = |stderr: &str| -> String {
        stderr
            .lines()
            .find(|l| l.starts_with("error:"))
            .unwrap_or_else(|| panic!("no error line: {stderr}"))
            .to_string()
    };
    let refusals: [&[&str]; 2] = [
        &[
            ENDLESS_RELAXATION,
            "drop.0.place=\"center\"",
            "drop.0.center=[0.0, 10.0]",
        ],
        &[ENDLESS_RELAXATION, "domain.max=[20.0, 700.0]"],
    ];
    for (k, sets) in refusals.iter().enumerate() {
        let sets = strings(sets);
        let one = error(&run_logged(
            1,
            &scene("impact.toml"),
            &sets,
            &dir.join(format!("r{k}-n1")),
            2,
        ));
        let three = error(&run_logged(
            3,
            &scene("impact.toml"),
            &sets,
            &dir.join(format!("r{k}-n3")),
            2,
        ));
        assert_eq!(one, three, "refusal {k}");
    }
    // Without a relaxation the placed drop meets the wall overlap check
    // itself, which each rank runs on its id block against the wall points
    // near its particles (no rank holds the whole wall): the same line.
    let unrelaxed = dir.join("wall-edge-unrelaxed.toml");
    let text = std::fs::read_to_string(scene("stress/wall-edge.toml")).unwrap();
    let text = text.replace("[relax]\nsteps = 1000\ndt = 0.01\n", "");
    assert!(!text.contains("[relax]"), "the scene without its relaxation");
    std::fs::write(&unrelaxed, text).unwrap();
    let sets = strings(&["drop.0.place=\"center\"", "drop.0.center=[30.0, 9.6]"]);
    let unrelaxed = unrelaxed.display().to_string();
    let one = error(&run_logged(1, &unrelaxed, &sets, &dir.join("wall-n1"), 2));
    let three = error(&run_logged(3, &unrelaxed, &sets, &dir.join("wall-n3"), 2));
    assert!(
        one.contains("drop 0 overlaps the wall: a particle at y = 0.400"),
        "{one}"
    );
    assert_eq!(one, three, "the wall overlap check");
    let stored = |ranks: usize| -> Vec<u8> {
        let cache = dir.join(format!("cache-n{ranks}"));
        let sets = [
            "relax.steps=100".to_string(),
            "run.steps=1".to_string(),
            format!("relax.cache_dir=\"{}\"", cache.display()),
        ];
        run_logged(
            ranks,
            &scene("coalescence.toml"),
            &sets,
            &dir.join(format!("store-n{ranks}")),
            0,
        );
        let files: Vec<_> = std::fs::read_dir(&cache).unwrap().map(|f| f.unwrap().path()).collect();
        assert_eq!(files.len(), 1, "{ranks} rank(s): {files:?}");
        std::fs::read(&files[0]).unwrap()
    };
    let (one, three) = (stored(1), stored(3));
    assert!(one.len() > 10_000, "a relaxed drop of {} bytes", one.len());
    assert!(one == three, "the relaxed drop stored by 3 ranks differs from 1 rank's");
}
