//! What the test binaries share. There is one binary per room of the source
//! (tests/<room>/main.rs: physics, domain, io, run, scene, cli, parallel,
//! analysis), and each includes this module with
//! `#[path = "../support/mod.rs"] mod support;`:
//!
//! - scratch directories and the shipped scenes;
//! - starting processes: the `dropmpi` binary itself, `mpirun -n K dropmpi`
//!   under a timeout (the launcher from `DROPMPI_MPIRUN`, default `mpirun`),
//!   `h5diff`; all through `output`/`spawn`, which hold off while a test has
//!   an HDF5 file open for writing (`no_children`);
//! - reading a run back: the snapshot files, one snapshot's datasets, the
//!   diagnostics.csv columns (through `dropmpi::io::csv::read_columns`);
//! - the relaxed-drop cache switch of the whole-run tests (`RELAX_CACHE`);
//! - a small deterministic random generator (`Lcg`);
//! - `solver`: every use the tests make of `dropmpi::run`, in one file.
#![allow(dead_code)]

pub mod solver;

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{OnceLock, RwLock, RwLockWriteGuard};

pub const BIN: &str = env!("CARGO_BIN_EXE_dropmpi");

/// Seconds an `mpirun` job may take before it counts as a hang.
const TIMEOUT_SECONDS: &str = "300";

// ---------------------------------------------------------------------------
// scratch directories and scenes
// ---------------------------------------------------------------------------

/// A fresh scratch directory for one test: `$TMPDIR/dropmpi-SUITE-PID-NAME`.
pub fn scratch(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dropmpi-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Path of a shipped scene (`input/NAME`).
pub fn scene(name: &str) -> String {
    format!("{}/input/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// A small valid scene writing to `output`: 2D, 20 steps, then `body`
/// (later keys in new tables).
pub fn scene_text(output: &Path, body: &str) -> String {
    format!(
        "dimension = 2\n[output]\ndir = \"{}\"\n[run]\nsteps = 20\n{body}\n",
        output.display()
    )
}

/// A 6 x 6 block in vacuum, isothermal, with the attraction: a body for `scene_text`.
pub const DROP: &str = "[[drop]]\nshape = \"block\"\nn = [6, 6]\ncenter = [0.0, 0.0]\n[attraction]\n[thermostat]\n";

/// A scene text parsed and validated (it must be valid).
pub fn setup(text: &str) -> dropmpi::scene::validate::Setup {
    let scene = dropmpi::scene::parse(text, &[]).expect("the scene parses");
    dropmpi::scene::validate::validate(scene).expect("the scene is valid")
}

/// Copy a finished run's directory (to continue or damage a copy of a run
/// that other tests read).
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

// ---------------------------------------------------------------------------
// processes
// ---------------------------------------------------------------------------

/// Held (shared) while a process starts; held exclusively by a test that has
/// an HDF5 file open for writing. HDF5 opens files without close-on-exec, so
/// a child started meanwhile would inherit the descriptor, and with it
/// HDF5's lock on the file, for its whole life: the next open of that file
/// ("unable to lock file") would fail until the child exits.
static STARTING: RwLock<()> = RwLock::new(());

/// No process starts while the guard lives: hold it around an in-process
/// write to an HDF5 file (and start no process while holding it).
pub fn no_children() -> RwLockWriteGuard<'static, ()> {
    STARTING.write().unwrap_or_else(|e| e.into_inner())
}

/// Start `cmd` (see `STARTING`).
pub fn spawn(cmd: &mut Command) -> Child {
    let _starting = STARTING.read().unwrap_or_else(|e| e.into_inner());
    cmd.spawn().unwrap_or_else(|e| {
        panic!(
            "cannot start {:?}: {e} (mpirun, h5diff: scripts/setup.sh; DROPMPI_MPIRUN: scripts/mpi-env.sh)",
            cmd.get_program()
        )
    })
}

/// Run `cmd` to its end and collect its output, as `Command::output` does.
pub fn output(cmd: &mut Command) -> Output {
    cmd.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped());
    spawn(cmd).wait_with_output().expect("wait for the child")
}

/// `dropmpi ARGS...` as a singleton MPI process (no mpirun), `RUST_LOG=warn`.
pub fn dropmpi<S: AsRef<OsStr>>(args: impl IntoIterator<Item = S>) -> Output {
    output(Command::new(BIN).args(args).env("RUST_LOG", "warn"))
}

/// The launcher the jobs start with: `DROPMPI_MPIRUN`, a program and its
/// extra arguments split on whitespace (`scripts/mpi-env.sh openmpi` sets
/// `mpirun.openmpi --oversubscribe`), or `mpirun` when it is unset or blank.
pub fn launcher() -> &'static [String] {
    static LAUNCHER: OnceLock<Vec<String>> = OnceLock::new();
    LAUNCHER.get_or_init(|| {
        let words: Vec<String> = std::env::var("DROPMPI_MPIRUN")
            .unwrap_or_default()
            .split_whitespace()
            .map(String::from)
            .collect();
        if words.is_empty() {
            vec!["mpirun".to_string()]
        } else {
            words
        }
    })
}

/// The `timeout 300 LAUNCHER -n RANKS dropmpi ARGS...` command (`launcher`:
/// `mpirun` by default), `RUST_LOG=warn`.
pub fn mpirun<S: AsRef<OsStr>>(ranks: usize, args: impl IntoIterator<Item = S>) -> Command {
    let mut cmd = Command::new("timeout");
    cmd.arg(TIMEOUT_SECONDS)
        .args(launcher())
        .args(["-n", &ranks.to_string(), BIN])
        .args(args)
        .env("RUST_LOG", "warn");
    cmd
}

/// `mpirun -n RANKS dropmpi SCENE --set S... --output OUT EXTRA...`.
pub fn command<S: AsRef<str>>(ranks: usize, scene: &str, sets: &[S], out: &Path, extra: &[&str]) -> Command {
    let mut args: Vec<String> = vec![scene.into()];
    for s in sets {
        args.push("--set".into());
        args.push(s.as_ref().to_string());
    }
    args.push("--output".into());
    args.push(out.display().to_string());
    args.extend(extra.iter().map(|s| s.to_string()));
    mpirun(ranks, args)
}

/// Run and require exit code `code` (a hang fails through the timeout); returns stderr.
pub fn run_expecting<S: AsRef<str>>(
    ranks: usize,
    scene: &str,
    sets: &[S],
    out: &Path,
    extra: &[&str],
    code: i32,
) -> String {
    let result = output(&mut command(ranks, scene, sets, out, extra));
    let stderr = String::from_utf8_lossy(&result.stderr).into_owned();
    assert_eq!(result.status.code(), Some(code), "{ranks} rank(s): {stderr}");
    stderr
}

/// Require exit 0 of a finished process; returns its stderr.
pub fn assert_success(result: &Output) -> String {
    let stderr = String::from_utf8_lossy(&result.stderr).into_owned();
    assert_eq!(result.status.code(), Some(0), "{stderr}");
    stderr
}

/// `h5diff a b` finds no difference (exit 0); else its report.
pub fn h5_same(a: &Path, b: &Path) -> Result<(), String> {
    let diff = output(Command::new("h5diff").arg(a).arg(b));
    match diff.status.code() {
        Some(0) => Ok(()),
        _ => Err(format!(
            "h5diff {} {}: {}{}",
            a.display(),
            b.display(),
            String::from_utf8_lossy(&diff.stdout),
            String::from_utf8_lossy(&diff.stderr)
        )),
    }
}

/// The commit the binary must report: `git rev-parse HEAD` of this tree
/// (possibly with `-dirty`), or "unknown" outside git.
pub fn commit_ok(commit: &str) -> bool {
    let head = Some(output(Command::new("git").args([
        "-C",
        env!("CARGO_MANIFEST_DIR"),
        "rev-parse",
        "HEAD",
    ])))
    .filter(|o| o.status.success())
    .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    match head {
        Some(head) => commit == head || commit == format!("{head}-dirty"),
        None => commit == "unknown",
    }
}

// ---------------------------------------------------------------------------
// reading a run back
// ---------------------------------------------------------------------------

/// The snapshot files (`snap_<step>.h5`) of a run, in step order.
pub fn snapshot_names(out: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(out.join("snapshots"))
        .expect("snapshots directory")
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("snap_") && n.ends_with(".h5"))
        .collect();
    names.sort();
    names
}

/// The last snapshot of a run.
pub fn last_snapshot(out: &Path) -> PathBuf {
    let last = snapshot_names(out).pop().expect("a snapshot");
    out.join("snapshots").join(last)
}

/// One snapshot (or checkpoint) opened for reading.
pub struct Snapshot {
    pub file: hdf5::File,
}

impl Snapshot {
    pub fn open(path: &Path) -> Self {
        let file = hdf5::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        Self { file }
    }

    /// A per-particle column, `particles/NAME`.
    pub fn column<T: hdf5::H5Type>(&self, name: &str) -> ndarray::Array1<T> {
        self.file
            .dataset(&format!("particles/{name}"))
            .and_then(|d| d.read_1d::<T>())
            .unwrap_or_else(|e| panic!("particles/{name}: {e}"))
    }

    /// A per-particle vector, `particles/NAME` (N x D).
    pub fn rows(&self, name: &str) -> ndarray::Array2<f64> {
        self.file
            .dataset(&format!("particles/{name}"))
            .and_then(|d| d.read_2d::<f64>())
            .unwrap_or_else(|e| panic!("particles/{name}: {e}"))
    }

    /// A scalar attribute of the file.
    pub fn attr<T: hdf5::H5Type>(&self, name: &str) -> T {
        self.file
            .attr(name)
            .and_then(|a| a.read_scalar::<T>())
            .unwrap_or_else(|e| panic!("attribute {name}: {e}"))
    }
}

/// A run's diagnostics.csv by column.
pub fn diagnostics(out: &Path) -> BTreeMap<String, Vec<f64>> {
    dropmpi::io::csv::read_columns(&out.join("diagnostics.csv")).unwrap_or_else(|e| panic!("{e}"))
}

// ---------------------------------------------------------------------------
// the relaxed-drop cache of the whole-run tests
// ---------------------------------------------------------------------------

/// The switch of the relaxed-drop cache (scene key `relax.cache_dir`, issue
/// 12): when on, every run of the run room (tests/run: stress and validation
/// cases, `whole_run_sets`) passes `--set relax.cache_dir="DIR"`, one DIR
/// per test binary, so that a drop relaxed once is reused by every later run
/// of the same drop (the stress impacts relax the same D 39.6 drop eight
/// times without it).
pub const RELAX_CACHE: bool = true;

/// The cache directory of this test binary (made on first use).
pub fn relax_cache_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| scratch("relax-cache", env!("CARGO_CRATE_NAME")))
}

/// `sets` for a whole run of the scene file `scene`, with the relaxed-drop
/// cache when it is on and the scene relaxes its drops (a scene without
/// `[relax]` gets no `relax.*` key, which would switch relaxation on).
pub fn whole_run_sets(scene: &str, sets: &[&str]) -> Vec<String> {
    let mut all: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    if RELAX_CACHE && relaxes(scene, sets) {
        all.push(format!("relax.cache_dir=\"{}\"", relax_cache_dir().display()));
    }
    all
}

/// Does the scene file (with these sets) have a `[relax]` section?
fn relaxes(scene: &str, sets: &[&str]) -> bool {
    let text = std::fs::read_to_string(scene).unwrap_or_else(|e| panic!("{scene}: {e}"));
    let table: toml::Table = text.parse().unwrap_or_else(|e| panic!("{scene}: {e}"));
    table.contains_key("relax") || sets.iter().any(|s| s.starts_with("relax."))
}

// ---------------------------------------------------------------------------
// deterministic pseudo-random numbers
// ---------------------------------------------------------------------------

/// A 64-bit linear congruential generator (Knuth's constants): the same
/// numbers on every run, no random crate. `Lcg(seed)` starts at `seed`
/// itself; `Lcg::new(seed)` mixes the seed first.
pub struct Lcg(pub u64);

impl Lcg {
    pub fn new(seed: u64) -> Self {
        let mut r = Lcg(seed ^ 0x9E37_79B9_7F4A_7C15);
        for _ in 0..4 {
            r.next_u64();
        }
        r
    }

    /// The next state (all 64 bits).
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0
    }

    /// The top 53 bits of the next state.
    pub fn next_53(&mut self) -> u64 {
        self.next_u64() >> 11
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.next_53() as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// A vector with every component uniform in [lo, hi).
    pub fn vector<const D: usize>(&mut self, lo: f64, hi: f64) -> nalgebra::SVector<f64, D> {
        nalgebra::SVector::<f64, D>::from_fn(|_, _| self.range(lo, hi))
    }

    /// A uniform point in the ball of radius `r` (rejection), never at 0.
    pub fn in_ball<const D: usize>(&mut self, r: f64) -> nalgebra::SVector<f64, D> {
        loop {
            let x = self.vector::<D>(-r, r);
            let n2 = x.norm_squared();
            if n2 < r * r && n2 > 1e-6 * r * r {
                return x;
            }
        }
    }

    /// Fisher-Yates permutation of 0..n.
    pub fn permutation(&mut self, n: usize) -> Vec<usize> {
        let mut p: Vec<usize> = (0..n).collect();
        for k in (1..n).rev() {
            let j = (self.next_u64() % (k as u64 + 1)) as usize;
            p.swap(k, j);
        }
        p
    }
}
