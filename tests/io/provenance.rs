//! Provenance (issue 11): a run writes `OUT/provenance.toml` (version,
//! commit, ranks, threads, command, date, host), a restart rewrites it;
//! every snapshot carries the material (`mass`, `h`, `H`), the `version`
//! and a `unit` text on every dataset, with the SI scales under `[units]`.
//! (`--version` naming the commit: tests/cli.)

use std::path::Path;

use crate::support::{self, commit_ok, run_expecting, scene, snapshot_names, BIN};

fn provenance(out: &Path) -> toml::Table {
    let text = std::fs::read_to_string(out.join("provenance.toml")).expect("provenance.toml");
    text.parse().unwrap_or_else(|e| panic!("provenance.toml: {e}\n{text}"))
}

/// A scalar text attribute (fixed-length string).
fn text(loc: &hdf5::Location, name: &str) -> String {
    let attr = loc.attr(name).unwrap_or_else(|e| panic!("attribute {name}: {e}"));
    attr.read_scalar::<hdf5::types::FixedUnicode<1024>>()
        .unwrap_or_else(|e| panic!("attribute {name}: {e}"))
        .as_str()
        .to_string()
}

fn f64_attr(loc: &hdf5::Location, name: &str) -> f64 {
    loc.attr(name)
        .and_then(|a| a.read_scalar::<f64>())
        .unwrap_or_else(|e| panic!("attribute {name}: {e}"))
}

#[test]
fn a_run_records_its_provenance_and_a_restart_rewrites_it() {
    let out = support::scratch("provenance", "run").join("out");
    let sets = [
        "run.steps=30",
        "checkpoint.every_steps=10",
        "decomposition.rebalance_every=10",
        "output.snapshot_every=10",
    ];
    let before = std::time::SystemTime::now();
    run_expecting(2, &scene("formation.toml"), &sets, &out, &[], 0);
    let p = provenance(&out);
    for key in ["version", "commit", "ranks", "threads", "command", "date", "host"] {
        assert!(p.contains_key(key), "{key} missing: {p:?}");
    }
    assert_eq!(p["version"].as_str(), Some(env!("CARGO_PKG_VERSION")));
    let commit = p["commit"].as_str().unwrap();
    assert!(commit_ok(commit), "commit {commit}");
    assert_eq!(p["ranks"].as_integer(), Some(2));
    assert_eq!(p["threads"].as_integer(), Some(1));
    let command: Vec<&str> = p["command"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap())
        .collect();
    assert_eq!(command[0], BIN, "{command:?}");
    assert_eq!(command[1], scene("formation.toml"));
    assert!(command.contains(&"run.steps=30"), "{command:?}");
    assert_eq!(command.last(), Some(&out.to_str().unwrap()), "{command:?}");
    // UTC, RFC 3339, to the second, and today.
    let date = p["date"].as_str().unwrap();
    let today = dropmpi::io::provenance::rfc3339(before);
    assert_eq!(date.len(), 20, "{date}");
    assert!(date.ends_with('Z') && &date[10..11] == "T", "{date}");
    assert_eq!(&date[..10], &today[..10], "{date} vs {today}");
    assert!(date >= &today[..], "{date} before {today}");
    let host = p["host"].as_str().unwrap();
    assert!(!host.is_empty());
    assert_eq!(host, dropmpi::io::provenance::host_name());

    // A restart on one rank rewrites it.
    let checkpoint = out.join("checkpoint.h5");
    let restart = ["--restart", checkpoint.to_str().unwrap()];
    run_expecting(1, &scene("formation.toml"), &["run.steps=40"], &out, &restart, 0);
    let p = provenance(&out);
    assert_eq!(p["ranks"].as_integer(), Some(1));
    let command = p["command"].as_array().unwrap();
    assert!(command.iter().any(|a| a.as_str() == Some("--restart")), "{command:?}");
}

/// Every snapshot dataset and its unit text without `[units]`.
const REDUCED: [(&str, &str); 9] = [
    ("id", "none"),
    ("kind", "none; 0 fluid, 1 wall, 2 excluded"),
    ("origin", "none"),
    ("position", "reduced length"),
    ("velocity", "reduced velocity"),
    ("density", "reduced density"),
    ("pressure", "reduced pressure"),
    ("temperature", "reduced temperature"),
    ("internal_energy", "reduced energy per mass"),
];

/// The formation drop (h 2.5, default H = 2h), reduced and with `[units]`.
#[test]
fn snapshots_carry_the_material_version_and_units() {
    let dir = support::scratch("provenance", "snapshots");
    let short = ["run.steps=10", "output.snapshot_every=10"];
    let with_units = [
        "run.steps=10",
        "output.snapshot_every=10",
        "units.diameter=1 mm",
        "units.speed=0.1 m/s",
    ];
    for (label, sets) in [("reduced", &short[..]), ("units", &with_units[..])] {
        let out = dir.join(label);
        run_expecting(1, &scene("formation.toml"), sets, &out, &[], 0);
        let resolved: toml::Table = std::fs::read_to_string(out.join("scene.toml"))
            .unwrap()
            .parse()
            .unwrap();
        let mass = resolved["material"]["mass"].as_float().unwrap();
        let names = snapshot_names(&out);
        assert_eq!(names.len(), 2, "{label}: {names:?}");
        for name in names {
            let path = out.join("snapshots").join(&name);
            let file = hdf5::File::open(&path).unwrap();
            let what = format!("{label}, {name}");
            assert_eq!(text(&file, "format"), "dropmpi snapshot 2", "{what}");
            assert_eq!(text(&file, "version"), env!("CARGO_PKG_VERSION"), "{what}");
            assert_eq!(f64_attr(&file, "mass"), mass, "{what}");
            assert_eq!(f64_attr(&file, "h"), 2.5, "{what}");
            assert_eq!(f64_attr(&file, "H"), 5.0, "{what}");
            let scales = (label == "units").then(|| (f64_attr(&file, "length_unit_m"), f64_attr(&file, "time_unit_s")));
            let group = file.group("particles").unwrap();
            let mut members = group.member_names().unwrap();
            members.sort();
            let mut expected: Vec<&str> = REDUCED.iter().map(|r| r.0).collect();
            expected.sort();
            assert_eq!(members, expected, "{what}");
            for (dataset, reduced) in REDUCED {
                let unit = text(&group.dataset(dataset).unwrap(), "unit");
                let want = match (dataset, scales) {
                    ("position", Some((l, _))) => format!("{reduced}; 1 = {l:e} m"),
                    ("velocity", Some((l, t))) => format!("{reduced}; 1 = {:e} m/s", l / t),
                    ("internal_energy", Some((l, t))) => format!("{reduced}; 1 = {:e} J/kg", (l / t) * (l / t)),
                    _ => reduced.to_string(),
                };
                assert_eq!(unit, want, "{what}: particles/{dataset}");
            }
            let verified = support::dropmpi([Path::new("verify"), &path]);
            assert_eq!(
                verified.status.code(),
                Some(0),
                "{what}: {}",
                String::from_utf8_lossy(&verified.stderr)
            );
        }
    }
}

/// Delete attribute `name` of `loc` (the hdf5 crate has no call for it).
fn delete_attr(loc: &hdf5::Location, name: &str) {
    let name = std::ffi::CString::new(name).unwrap();
    // SAFETY: a live location id and a NUL-terminated name.
    let status = hdf5::sync::sync(|| unsafe { hdf5_sys::h5a::H5Adelete(loc.id(), name.as_ptr()) });
    assert!(status >= 0, "H5Adelete");
}

/// A snapshot of format 1 (no material, version or units; its
/// `attributes_checksum` of step, time, dimension and units) still verifies.
#[test]
fn format_1_snapshots_still_verify() {
    let out = support::scratch("provenance", "format1").join("out");
    run_expecting(1, &scene("formation.toml"), &["run.steps=10"], &out, &[], 0);
    let path = out.join("snapshots/snap_00000010.h5");
    {
        // No process may start while the file is open for writing.
        let _no_children = support::no_children();
        let file = hdf5::File::open_rw(&path).unwrap();
        for name in ["mass", "h", "H", "version", "format", "attributes_checksum"] {
            delete_attr(&file, name);
        }
        for (dataset, _) in REDUCED {
            delete_attr(&file.dataset(&format!("particles/{dataset}")).unwrap(), "unit");
        }
        let format = hdf5::types::FixedAscii::<18>::from_ascii("dropmpi snapshot 1").unwrap();
        file.new_attr::<hdf5::types::FixedAscii<18>>()
            .create("format")
            .unwrap()
            .write_scalar(&format)
            .unwrap();
        let step = file.attr("step").unwrap().read_scalar::<u64>().unwrap();
        let mut words = vec![step, f64_attr(&file, "time").to_bits(), 2];
        words.extend(text(&file, "units").bytes().map(u64::from));
        file.new_attr::<u64>()
            .create("attributes_checksum")
            .unwrap()
            .write_scalar(&dropmpi::io::checksum::partial(&words, 0))
            .unwrap();
    }
    let verified = support::dropmpi([Path::new("verify"), &path]);
    assert_eq!(
        String::from_utf8_lossy(&verified.stdout).trim(),
        format!("{}: ok: snapshot, 400 particles, step 10", path.display()),
        "{}",
        String::from_utf8_lossy(&verified.stderr)
    );
}
