//! File integrity (issue 6): `dropmpi verify` accepts whole snapshots and
//! checkpoints; a file cut short or with bytes changed (in the HDF5
//! metadata or in a dataset's data) is refused by `dropmpi verify` and by
//! `--restart` with exit code 2 and exactly one `error:` line naming the
//! file: no panic, no HDF5 error stack, nothing written. A change that
//! `verify` lets through must be one that changes nothing `h5diff` sees
//! (unused bytes of the file). Offsets are chosen by proptest with a fixed
//! seed, so every run tries the same files.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use crate::support::{self, run_expecting, scene};

/// A short formation run: a snapshot at step 30 and a checkpoint.
const SETS: &[&str] = &[
    "run.steps=30",
    "checkpoint.every_steps=10",
    "decomposition.rebalance_every=10",
    "output.snapshot_every=1000",
];

struct Files {
    dir: PathBuf,
    snapshot: PathBuf,
    checkpoint: PathBuf,
}

fn files() -> &'static Files {
    static FILES: OnceLock<Files> = OnceLock::new();
    FILES.get_or_init(|| {
        let dir = support::scratch("files", "run");
        let out = dir.join("out");
        run_expecting(1, &scene("formation.toml"), SETS, &out, &[], 0);
        Files {
            snapshot: out.join("snapshots/snap_00000030.h5"),
            checkpoint: out.join("checkpoint.h5"),
            dir,
        }
    })
}

/// `dropmpi verify FILE` (no mpirun: a singleton MPI process).
fn verify(file: &Path) -> std::process::Output {
    support::dropmpi([Path::new("verify"), file])
}

/// Exit 2, one `error: FILE: ...` line, no panic, no HDF5 error stack.
fn assert_one_clear_error(output: &std::process::Output, file: &Path, what: &str) -> Result<String, TestCaseError> {
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    let code = output.status.code();
    prop_assert!(
        code == Some(2),
        "{what}: exit {code:?} (signal {:?}), stderr: {stderr}",
        std::os::unix::process::ExitStatusExt::signal(&output.status)
    );
    prop_assert!(!stderr.contains("panicked"), "{what}: a panic: {stderr}");
    prop_assert!(
        !stderr.contains("HDF5-DIAG") && !stderr.contains("#000:"),
        "{what}: an HDF5 error stack: {stderr}"
    );
    let lines: Vec<&str> = stderr.trim().lines().collect();
    prop_assert_eq!(lines.len(), 1, "{}: one line: {}", what, stderr);
    prop_assert!(lines[0].starts_with("error: "), "{what}: {stderr}");
    prop_assert!(
        lines[0].contains(&file.display().to_string()),
        "{what}: names the file: {stderr}"
    );
    Ok(lines[0].to_string())
}

#[test]
fn whole_files_verify_on_any_rank_count() {
    let f = files();
    for ranks in [1, 2] {
        let out = support::output(&mut support::mpirun(
            ranks,
            [Path::new("verify"), &f.checkpoint, &f.snapshot],
        ));
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{stdout}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let lines: Vec<&str> = stdout.lines().collect();
        assert_eq!(lines.len(), 2, "{stdout}");
        assert!(lines[0].starts_with(&format!(
            "{}: ok: checkpoint, 400 particles, step ",
            f.checkpoint.display()
        )));
        assert_eq!(
            lines[1],
            format!("{}: ok: snapshot, 400 particles, step 30", f.snapshot.display())
        );
    }
    // One bad file among good ones: its line, exit 2, the others still ok.
    let missing = f.dir.join("missing.h5");
    let out = support::dropmpi([Path::new("verify"), &f.snapshot, &missing]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stdout).contains(": ok: snapshot"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.starts_with(&format!("error: {}: cannot be read", missing.display())),
        "{stderr}"
    );
    // A scene file is not a snapshot.
    let not_hdf5 = verify(Path::new(&scene("formation.toml")));
    let stderr = String::from_utf8_lossy(&not_hdf5.stderr);
    assert_eq!(not_hdf5.status.code(), Some(2));
    assert!(stderr.contains("cannot be read as an HDF5 file"), "{stderr}");
}

/// Where each dataset's data lies in a file (contiguous layout).
fn data_regions(file: &Path) -> Vec<(String, u64, u64)> {
    let h5 = hdf5::File::open(file).unwrap();
    let group = h5.group("particles").unwrap();
    let mut regions = Vec::new();
    for name in group.member_names().unwrap() {
        let ds = group.dataset(&name).unwrap();
        let offset = ds.offset().expect("contiguous data");
        regions.push((name, offset, ds.storage_size()));
    }
    regions.sort_by_key(|r| r.1);
    regions
}

#[derive(Clone, Debug)]
enum Damage {
    /// Keep this fraction of the file.
    Truncate(f64),
    /// XOR a byte of dataset k's data (element fraction, mask).
    Data(usize, f64, u8),
    /// XOR a byte at a fraction of the metadata (outside every dataset's data).
    Metadata(f64, u8),
    /// Overwrite a few bytes anywhere.
    Overwrite(f64, Vec<u8>),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        1 => (0.0..1.0f64).prop_map(Damage::Truncate),
        2 => (any::<usize>(), 0.0..1.0f64, 1u8..=255).prop_map(|(k, at, mask)| Damage::Data(k, at, mask)),
        3 => (0.0..1.0f64, 1u8..=255).prop_map(|(at, mask)| Damage::Metadata(at, mask)),
        1 => (0.0..1.0f64, prop::collection::vec(any::<u8>(), 1..16)).prop_map(|(at, b)| Damage::Overwrite(at, b)),
    ]
}

/// Apply a damage: the bytes and a description (with the offset).
fn apply(bytes: &[u8], regions: &[(String, u64, u64)], d: &Damage) -> (Vec<u8>, String, bool) {
    let mut out = bytes.to_vec();
    let len = bytes.len();
    match d {
        Damage::Truncate(f) => {
            let keep = ((len as f64) * f) as usize;
            out.truncate(keep);
            (out, format!("cut to {keep} of {len} bytes"), true)
        }
        Damage::Data(k, at, mask) => {
            let (name, offset, size) = &regions[k % regions.len()];
            let pos = *offset as usize + ((*size as f64) * at) as usize;
            out[pos] ^= mask;
            (
                out,
                format!("byte {pos} (data of particles/{name}) ^= {mask:#04x}"),
                true,
            )
        }
        Damage::Metadata(at, mask) => {
            let meta: Vec<usize> = (0..len)
                .filter(|&p| !regions.iter().any(|r| (p as u64) >= r.1 && (p as u64) < r.1 + r.2))
                .collect();
            let pos = meta[((meta.len() as f64) * at) as usize % meta.len()];
            out[pos] ^= mask;
            (out, format!("byte {pos} (metadata) ^= {mask:#04x}"), false)
        }
        Damage::Overwrite(at, b) => {
            let pos = ((len as f64) * at) as usize;
            for (i, byte) in b.iter().enumerate() {
                if let Some(slot) = out.get_mut(pos + i) {
                    *slot = *byte;
                }
            }
            let changed = out != bytes;
            let in_data = regions
                .iter()
                .any(|r| (pos as u64) < r.1 + r.2 && (pos + b.len()) as u64 > r.1);
            (
                out,
                format!("bytes {pos}..{} overwritten with {b:02x?}", pos + b.len()),
                changed && in_data,
            )
        }
    }
}

#[test]
fn damaged_files_are_refused_with_one_clear_line() {
    let f = files();
    let outcomes = std::cell::RefCell::new(std::collections::BTreeMap::<String, usize>::new());
    let started = std::time::Instant::now();
    for (label, original) in [("checkpoint", &f.checkpoint), ("snapshot", &f.snapshot)] {
        let bytes = std::fs::read(original).unwrap();
        let regions = data_regions(original);
        let damaged = f.dir.join(format!("damaged-{label}.h5"));
        let mut runner = TestRunner::new(Config {
            cases: 60,
            failure_persistence: None,
            rng_seed: RngSeed::Fixed(if label == "checkpoint" {
                0xf11e_0001
            } else {
                0xf11e_0002
            }),
            max_shrink_iters: 50,
            ..Config::default()
        });
        let result = runner.run(&damage(), |d| {
            let (out, what, must_fail) = apply(&bytes, &regions, &d);
            std::fs::write(&damaged, &out).unwrap();
            let what = format!("{label}: {what}");
            let verified = verify(&damaged);
            if verified.status.code() == Some(0) {
                // Only a change nobody reads may pass: unused bytes.
                prop_assert!(
                    !must_fail,
                    "{what}: verify passed: {}",
                    String::from_utf8_lossy(&verified.stdout)
                );
                prop_assert!(
                    support::h5_same(original, &damaged).is_ok(),
                    "{what}: verify passed, but h5diff sees a change"
                );
                *outcomes
                    .borrow_mut()
                    .entry(format!("{label}: unused bytes, verify ok"))
                    .or_default() += 1;
                return Ok(());
            }
            let line = assert_one_clear_error(&verified, &damaged, &format!("verify, {what}"))?;
            let reason = if line.contains("does not match its checksum") {
                "a dataset's checksum"
            } else if line.contains("attributes_checksum") {
                "the root attributes' checksum"
            } else if line.contains("metadata checksum") {
                "HDF5's metadata checksum"
            } else if line.contains("cannot be read as an HDF5 file") {
                "not HDF5 / cut short"
            } else {
                "other HDF5 or format error"
            };
            *outcomes
                .borrow_mut()
                .entry(format!("{label}: verify refused ({reason})"))
                .or_default() += 1;
            if label == "checkpoint" {
                let target = f.dir.join("restart-out");
                let _ = std::fs::remove_dir_all(&target);
                let mut args: Vec<std::ffi::OsString> = vec![scene("formation.toml").into()];
                for s in SETS.iter().chain(&["run.steps=40"]) {
                    args.extend(["--set".into(), s.into()]);
                }
                args.extend(["--output".into(), target.clone().into()]);
                args.extend(["--restart".into(), damaged.clone().into()]);
                let restarted = support::dropmpi(&args);
                assert_one_clear_error(&restarted, &damaged, &format!("--restart, {what}"))?;
                prop_assert!(!target.exists(), "{what}: --restart wrote {}", target.display());
            }
            Ok(())
        });
        if let Err(e) = result {
            panic!("{e}");
        }
    }
    println!("damaged files in {:.1} s:", started.elapsed().as_secs_f64());
    for (k, v) in outcomes.borrow().iter() {
        println!("  {v:4}  {k}");
    }
}

/// Each dataset of a checkpoint: a flipped bit in its data is named by its checksum.
#[test]
fn a_flipped_bit_in_any_dataset_is_named() {
    let f = files();
    let bytes = std::fs::read(&f.checkpoint).unwrap();
    for (name, offset, size) in data_regions(&f.checkpoint) {
        let mut out = bytes.clone();
        out[(offset + size / 2) as usize] ^= 0x01;
        let damaged = f.dir.join(format!("bit-{name}.h5"));
        std::fs::write(&damaged, &out).unwrap();
        let result = verify(&damaged);
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(2), "{name}: {stderr}");
        assert!(
            stderr.contains(&format!("dataset particles/{name} does not match its checksum")),
            "{name}: {stderr}"
        );
    }
}

/// The two defences against damaged metadata crashing HDF5 itself: the
/// HDF5 1.8 file format (superblock 2: checksummed object headers; in the
/// 1.0 format a flipped byte of an attribute header segfaulted H5Aopen) and
/// fixed-length text attributes (a damaged global heap, where variable-length
/// strings live, made H5HG_read loop forever).
#[test]
fn files_use_checksummed_metadata_and_fixed_length_text() {
    let f = files();
    for file in [&f.checkpoint, &f.snapshot] {
        let dump = |flag: &str| {
            let out = support::output(Command::new("h5dump").arg(flag).arg(file));
            String::from_utf8_lossy(&out.stdout).into_owned()
        };
        assert!(dump("-B").contains("SUPERBLOCK_VERSION 2"), "{}", file.display());
        let attributes = dump("-A");
        assert!(attributes.contains("STRSIZE"), "{attributes}");
        assert!(
            !attributes.contains("H5T_VARIABLE"),
            "a variable-length string: {attributes}"
        );
    }
}
