//! Checkpoints and restarts (issue 5): a run that writes a checkpoint and is
//! restarted from it ends with the same bits as one run straight through,
//! on the same or another rank count, also when it was stopped by SIGTERM;
//! a damaged checkpoint or one of another scene is refused with one line.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::support::{self, command, h5_same, run_expecting, scene, snapshot_names};

fn scratch(name: &str) -> PathBuf {
    support::scratch("restart", name)
}

/// The coalescence scene, short: energy mode with heat conduction (u and
/// its rate must survive the restart), faces moving every 50 steps.
const COALESCENCE: &[&str] = &[
    "relax.steps=100",
    "output.snapshot_every=100",
    "decomposition.rebalance_every=50",
    "checkpoint.every_steps=100",
];

fn with<'a>(base: &[&'a str], more: &[&'a str]) -> Vec<&'a str> {
    base.iter().chain(more).copied().collect()
}

/// `b` ends like `a`: its diagnostics.csv is byte for byte `a`'s and every
/// snapshot at or after `from_step` that `a` has passes h5diff.
fn assert_same_end(a: &Path, b: &Path, from_step: u64, label: &str) {
    let csv_a = std::fs::read_to_string(a.join("diagnostics.csv")).unwrap();
    let csv_b = std::fs::read_to_string(b.join("diagnostics.csv")).unwrap();
    assert!(csv_a.lines().count() > 20, "{label}: diagnostics.csv is nearly empty");
    assert!(csv_a == csv_b, "{label}: diagnostics.csv differs");
    let late: Vec<String> = snapshot_names(a)
        .into_iter()
        .filter(|n| {
            n.trim_start_matches("snap_")
                .trim_end_matches(".h5")
                .parse::<u64>()
                .unwrap()
                >= from_step
        })
        .collect();
    assert!(!late.is_empty(), "{label}: no snapshot after step {from_step}");
    for name in &late {
        if let Err(e) = h5_same(&a.join("snapshots").join(name), &b.join("snapshots").join(name)) {
            panic!("{label}: {e}");
        }
    }
}

fn checkpoint_step(out: &Path) -> u64 {
    assert!(out.join("checkpoint.h5").exists(), "checkpoint.h5 written");
    support::Snapshot::open(&out.join("checkpoint.h5")).attr::<u64>("step")
}

/// The first 150 steps of the short coalescence on `ranks` rank(s), run once
/// per test binary (tests copy it before they continue it): a checkpoint at
/// step 100.
fn first_part(ranks: usize) -> &'static Path {
    static RUNS: [OnceLock<PathBuf>; 3] = [OnceLock::new(), OnceLock::new(), OnceLock::new()];
    RUNS[ranks].get_or_init(|| {
        let out = scratch(&format!("first-n{ranks}")).join("out");
        run_expecting(
            ranks,
            &scene("coalescence.toml"),
            &with(COALESCENCE, &["run.steps=150"]),
            &out,
            &[],
            0,
        );
        out
    })
}

/// The short coalescence run straight to step 300 on 1 rank, once per test
/// binary: what every restart below must end with.
fn straight_300() -> &'static Path {
    static RUN: OnceLock<PathBuf> = OnceLock::new();
    RUN.get_or_init(|| {
        let out = scratch("straight").join("out");
        run_expecting(
            1,
            &scene("coalescence.toml"),
            &with(COALESCENCE, &["run.steps=300"]),
            &out,
            &[],
            0,
        );
        out
    })
}

/// 300 steps straight against 150 steps (checkpoint at step 100, which is
/// no rebuild step: the restart builds its lists from the stored list
/// positions), then a restart to 300: first on the same rank count, then
/// with a different one after the restart.
#[test]
fn restart_continues_bit_for_bit_on_any_rank_count() {
    let dir = scratch("bits");
    let straight = straight_300();
    for (first, second) in [(2, 2), (2, 1), (1, 3)] {
        let out = dir.join(format!("n{first}-n{second}"));
        support::copy_dir(first_part(first), &out);
        let at = checkpoint_step(&out);
        assert_eq!(at, 100, "the checkpoint is written at the step it is due");
        let rebuilds_next = support::Snapshot::open(&out.join("checkpoint.h5")).attr::<u8>("rebuilds_next");
        assert_eq!(
            rebuilds_next, 0,
            "the checkpoint's next step rebuilds: the case tests nothing new"
        );
        let ckpt = out.join("checkpoint.h5").display().to_string();
        run_expecting(
            second,
            &scene("coalescence.toml"),
            &with(COALESCENCE, &["run.steps=300"]),
            &out,
            &["--restart", &ckpt],
            0,
        );
        assert_same_end(straight, &out, at, &format!("{first} rank(s), restart on {second}"));
        // The ParaView time series lists every snapshot, from both parts.
        let series = std::fs::read_to_string(out.join("snapshots/snapshots.xmf")).unwrap();
        let h5 = snapshot_names(&out).iter().filter(|n| n.ends_with(".h5")).count();
        assert_eq!(series.matches("<Grid Name=\"step").count(), h5, "{series}");
    }
}

/// A checkpoint of plain slabs (2 ranks) restarts on a grid of slabs on two
/// axes (4 ranks as 2 columns across x of 2 slabs across y,
/// `decomposition.slabs_per_column`): each rank reads its id block and the
/// records go to the owners of the grid's boxes; the end has the bits of 1
/// rank straight through.
#[test]
fn a_slab_checkpoint_restarts_on_a_grid_of_slabs() {
    let out = scratch("grid").join("n2-grid4");
    support::copy_dir(first_part(2), &out);
    let at = checkpoint_step(&out);
    let ckpt = out.join("checkpoint.h5").display().to_string();
    let mut cmd = command(
        4,
        &scene("coalescence.toml"),
        &with(COALESCENCE, &["run.steps=300", "decomposition.slabs_per_column=2"]),
        &out,
        &["--restart", &ckpt],
    );
    let report = support::assert_success(&support::output(cmd.env("RUST_LOG", "info")));
    assert!(report.contains("2 x 2 grid"), "not on the grid:\n{report}");
    assert_same_end(straight_300(), &out, at, "2 ranks, restart on a 2 x 2 grid");
}

/// A run stopped with SIGTERM writes a checkpoint, exits with code 4, and
/// its restart ends with the bits of the run that was not stopped.
#[test]
fn sigterm_writes_a_checkpoint_and_the_restart_ends_the_same() {
    let dir = scratch("sigterm");
    let sets = [
        "relax.steps=100",
        "output.snapshot_every=200",
        "decomposition.rebalance_every=50",
        "run.steps=1500",
    ];
    let straight = dir.join("straight");
    run_expecting(2, &scene("coalescence.toml"), &sets, &straight, &[], 0);
    let stopped = dir.join("stopped");
    let mut child = support::spawn(
        command(2, &scene("coalescence.toml"), &sets, &stopped, &[]).stderr(std::process::Stdio::null()),
    );
    // Wait until the time loop runs (the first diagnostics rows are out),
    // then signal the whole job the way a batch system does.
    let csv = stopped.join("diagnostics.csv");
    let started = std::time::Instant::now();
    while std::fs::read_to_string(&csv).map(|t| t.lines().count()).unwrap_or(0) < 3 {
        assert!(started.elapsed().as_secs() < 120, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    // SIGTERM to every rank, as Slurm's --signal does (MPICH's mpirun,
    // signalled itself, forwards it but may then exit 0: run-status records
    // the outcome for job scripts).
    let ranks = rank_pids(&stopped);
    assert_eq!(ranks.len(), 2, "rank processes found: {ranks:?}");
    for pid in ranks {
        // SAFETY: kill(2) with a pid read from /proc; at worst it has exited.
        unsafe {
            libc::kill(pid, libc::SIGTERM);
        }
    }
    let code = child.wait().unwrap().code();
    assert_eq!(code, Some(4), "exit code of a run stopped on SIGTERM");
    let status = std::fs::read_to_string(stopped.join("run-status")).unwrap();
    assert!(status.starts_with("4 stopped on SIGTERM at step "), "{status}");
    let at = checkpoint_step(&stopped);
    assert!(at < 1500, "checkpoint at step {at}");
    let ckpt = stopped.join("checkpoint.h5").display().to_string();
    run_expecting(2, &scene("coalescence.toml"), &sets, &stopped, &["--restart", &ckpt], 0);
    assert_same_end(
        &straight,
        &stopped,
        at,
        &format!("SIGTERM, checkpoint at step {at}, restarted"),
    );
}

/// The pids of the dropmpi processes writing to `out` (from /proc).
fn rank_pids(out: &Path) -> Vec<i32> {
    let needle = out.display().to_string();
    let mut pids = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(entry.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<String> = cmd
            .split(|&b| b == 0)
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        if args.first().is_some_and(|a| a == support::BIN) && args.iter().any(|a| a == &needle) {
            pids.push(pid);
        }
    }
    pids
}

/// Damaged checkpoints and checkpoints of another scene: exit 2, one line
/// naming the file and what is wrong, nothing written.
#[test]
fn bad_checkpoints_are_refused_with_a_clear_error() {
    let dir = scratch("bad");
    let out = first_part(1);
    let good = out.join("checkpoint.h5");
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.join("cut.h5");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let snapshot = out.join("snapshots/snap_00000100.h5");
    let cases: [(&Path, &[&str], &str); 3] = [
        (&cut, &[], "cannot be read as an HDF5 file"),
        (&snapshot, &[], "not a dropmpi checkpoint"),
        (
            &good,
            &["material.temperature=0.45"],
            "comes from another scene (material.temperature",
        ),
    ];
    for (k, (file, extra_sets, expected)) in cases.iter().enumerate() {
        let target = dir.join(format!("restart{k}"));
        let sets = with(&with(COALESCENCE, &["run.steps=300"]), extra_sets);
        let stderr = run_expecting(
            1,
            &scene("coalescence.toml"),
            &sets,
            &target,
            &["--restart", &file.display().to_string()],
            2,
        );
        assert!(stderr.contains(expected), "expected '{expected}' in: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "one line: {stderr}");
        assert!(!target.exists(), "nothing is written for a refused restart");
    }
}

/// A distributed restart reads each rank's id block and checks the whole
/// file all the same: damage in the last rows (rank 1's block on 2 ranks)
/// is refused on every rank with one line, a flipped value by the dataset's
/// checksum (partial sums added over the ranks), a kind code outside the
/// table (checksum made to match) by its particle's id.
#[test]
fn a_distributed_restart_refuses_damage_in_any_ranks_block() {
    let dir = scratch("bad-block");
    let good = first_part(1).join("checkpoint.h5");
    let n = support::Snapshot::open(&good).column::<u64>("id").len();
    let flipped = dir.join("flipped.h5");
    std::fs::copy(&good, &flipped).unwrap();
    {
        let file = hdf5::File::open_rw(&flipped).unwrap();
        let ds = file.dataset("particles/position").unwrap();
        let mut x: Vec<f64> = ds.read_raw().unwrap();
        let last = x.len() - 1;
        x[last] = f64::from_bits(x[last].to_bits() ^ 1);
        ds.write_raw(&x).unwrap();
    }
    let bad_kind = dir.join("kind.h5");
    std::fs::copy(&good, &bad_kind).unwrap();
    {
        let file = hdf5::File::open_rw(&bad_kind).unwrap();
        let ds = file.dataset("particles/kind").unwrap();
        let mut kinds: Vec<u8> = ds.read_raw().unwrap();
        kinds[n - 1] = 7;
        ds.write_raw(&kinds).unwrap();
        let sum = dropmpi::io::checksum::partial(&kinds, 0);
        ds.attr(dropmpi::io::checksum::ATTRIBUTE)
            .unwrap()
            .write_scalar(&sum)
            .unwrap();
    }
    let cases: [(&Path, String); 2] = [
        (
            &flipped,
            "dataset particles/position does not match its checksum".into(),
        ),
        (&bad_kind, format!("particle {} has kind 7", n - 1)),
    ];
    for (k, (file, expected)) in cases.iter().enumerate() {
        let target = dir.join(format!("restart{k}"));
        let stderr = run_expecting(
            2,
            &scene("coalescence.toml"),
            &with(COALESCENCE, &["run.steps=300"]),
            &target,
            &["--restart", &file.display().to_string()],
            2,
        );
        assert!(stderr.contains(expected.as_str()), "expected '{expected}' in: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "one line: {stderr}");
        assert!(!target.exists(), "nothing is written for a refused restart");
    }
}

/// A chain of distributed restarts across rank and thread counts: 2 ranks
/// x 2 threads to the first checkpoint, restarted on 1 rank x 3 threads to
/// the second, restarted on 3 ranks to the end: the bits of 1 rank straight
/// through.
#[test]
fn restarts_chain_2_then_1_then_3_ranks_with_threads() {
    let dir = scratch("chain");
    let straight = straight_300();
    let out = dir.join("chain");
    run_expecting(
        2,
        &scene("coalescence.toml"),
        &with(COALESCENCE, &["run.steps=150"]),
        &out,
        &["--threads", "2"],
        0,
    );
    let first = checkpoint_step(&out);
    let ckpt = out.join("checkpoint.h5").display().to_string();
    run_expecting(
        1,
        &scene("coalescence.toml"),
        &with(COALESCENCE, &["run.steps=250"]),
        &out,
        &["--restart", &ckpt, "--threads", "3"],
        0,
    );
    let second = checkpoint_step(&out);
    assert!(
        first < 150 && (200..250).contains(&second),
        "checkpoints at steps {first} and {second}"
    );
    run_expecting(
        3,
        &scene("coalescence.toml"),
        &with(COALESCENCE, &["run.steps=300"]),
        &out,
        &["--restart", &ckpt],
        0,
    );
    assert_same_end(straight, &out, first, "2 ranks x 2 threads, then 1 x 3, then 3 x 1");
}

/// A run whose particles were excluded (`domain.escape = "exclude"`: frozen
/// outside the box) restarts: the excluded particles are not "starting
/// outside the domain box" (a restart used to be refused with that error).
/// Positions, velocities and diagnostics.csv end with the bits of the run
/// straight through. The excluded particles' density, pressure and
/// temperature are not compared: they are no longer computed after the
/// exclusion, and a checkpoint does not carry them.
#[test]
fn a_run_with_excluded_particles_restarts() {
    let dir = scratch("excluded");
    let sets = [
        "run.steps=900",
        "relax.steps=200",
        "output.snapshot_every=300",
        "checkpoint.every_steps=400",
    ];
    let straight = dir.join("straight");
    let stderr = run_expecting(1, &scene("stress/wall-edge.toml"), &sets, &straight, &[], 0);
    let excluded_before = |text: &str, step: u64| {
        text.lines()
            .filter(|l| l.contains("excluded from the run"))
            .filter_map(|l| l.split("step ").nth(1)?.split(':').next()?.parse::<u64>().ok())
            .filter(|&s| s < step)
            .count()
    };
    let at = checkpoint_step(&straight);
    assert!(
        stderr.contains("excluded from the run") && excluded_before(&stderr, at) > 0,
        "particles excluded before the checkpoint at step {at}: {stderr}"
    );
    let restarted = dir.join("restarted");
    support::copy_dir(&straight, &restarted);
    let ckpt = restarted.join("checkpoint.h5").display().to_string();
    run_expecting(
        2,
        &scene("stress/wall-edge.toml"),
        &sets,
        &restarted,
        &["--restart", &ckpt],
        0,
    );
    let csv = |d: &Path| std::fs::read_to_string(d.join("diagnostics.csv")).unwrap();
    assert!(csv(&straight) == csv(&restarted), "diagnostics.csv differs");
    let last = |d: &Path| support::Snapshot::open(&d.join("snapshots/snap_00000900.h5"));
    let (a, b) = (last(&straight), last(&restarted));
    for name in ["position", "velocity"] {
        let (ra, rb) = (a.rows(name), b.rows(name));
        assert_eq!(ra.shape(), rb.shape());
        let same = ra.iter().zip(rb.iter()).all(|(x, y)| x.to_bits() == y.to_bits());
        assert!(same, "{name} differs after the restart");
    }
    assert_eq!(a.column::<u8>("kind"), b.column::<u8>("kind"));
}

/// Pair noise (`[pair_noise]`) keys its numbers by (seed, step, ids): a
/// restart on another rank count continues with the same numbers, so it ends
/// with the bits of the run that was not stopped.
#[test]
fn a_run_with_pair_noise_restarts_bit_for_bit() {
    let dir = scratch("noise");
    let sets = [
        "run.steps=300",
        "output.snapshot_every=100",
        "output.diagnostics_every=10",
        "checkpoint.every_steps=200",
        "pair_noise.temperature=0.02",
    ];
    let straight = dir.join("straight");
    run_expecting(1, &scene("formation.toml"), &sets, &straight, &[], 0);
    let at = checkpoint_step(&straight);
    assert!((200..300).contains(&at), "checkpoint at step {at}");
    let restarted = dir.join("restarted");
    support::copy_dir(&straight, &restarted);
    // The snapshots after the checkpoint must come from the restart, not the copy.
    let removed = snapshot_names(&restarted)
        .into_iter()
        .filter(|n| {
            n.ends_with(".h5")
                && n.trim_start_matches("snap_")
                    .trim_end_matches(".h5")
                    .parse::<u64>()
                    .unwrap()
                    > at
        })
        .inspect(|n| std::fs::remove_file(restarted.join("snapshots").join(n)).unwrap())
        .count();
    assert!(removed > 0, "no snapshot after the checkpoint at step {at}");
    let ckpt = restarted.join("checkpoint.h5").display().to_string();
    run_expecting(2, &scene("formation.toml"), &sets, &restarted, &["--restart", &ckpt], 0);
    assert_same_end(&straight, &restarted, at, "pair noise, 1 rank, restart on 2");
}
