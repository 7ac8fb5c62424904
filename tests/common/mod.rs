//! Helpers shared by the integration tests that run `mpirun ... dropmpi`.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

pub const BIN: &str = env!("CARGO_BIN_EXE_dropmpi");

/// A fresh scratch directory for one test.
pub fn scratch(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dropmpi-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Path of a shipped scene.
pub fn scene(name: &str) -> String {
    format!("{}/input/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// The `timeout 300 mpirun -n RANKS dropmpi SCENE --set ... --output OUT EXTRA...` command.
pub fn command(ranks: usize, scene: &str, sets: &[&str], out: &Path, extra: &[&str]) -> Command {
    let mut args: Vec<String> = vec![
        "300".into(),
        "mpirun".into(),
        "-n".into(),
        ranks.to_string(),
        BIN.into(),
        scene.into(),
    ];
    for s in sets {
        args.push("--set".into());
        args.push(s.to_string());
    }
    args.push("--output".into());
    args.push(out.display().to_string());
    args.extend(extra.iter().map(|s| s.to_string()));
    let mut cmd = Command::new("timeout");
    cmd.args(&args).env("RUST_LOG", "warn");
    cmd
}

/// Run and require exit code `code` (a hang fails through the timeout); returns stderr.
pub fn run_expecting(ranks: usize, scene: &str, sets: &[&str], out: &Path, extra: &[&str], code: i32) -> String {
    let result = command(ranks, scene, sets, out, extra)
        .output()
        .expect("timeout and mpirun (MPICH: scripts/setup.sh)");
    let stderr = String::from_utf8_lossy(&result.stderr).into_owned();
    assert_eq!(result.status.code(), Some(code), "{ranks} rank(s): {stderr}");
    stderr
}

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

/// `h5diff a b` finds no difference (exit 0); else its report.
pub fn h5_same(a: &Path, b: &Path) -> Result<(), String> {
    let diff = Command::new("h5diff")
        .arg(a)
        .arg(b)
        .output()
        .expect("h5diff (hdf5-tools)");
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
