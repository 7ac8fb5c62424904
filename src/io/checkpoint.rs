//! Checkpoints: every evolving quantity of a run, in global-id order, so
//! that `dropmpi SCENE --restart CHECKPOINT` continues bit for bit on any
//! rank count.
//!
//! What a step needs from the last one is the state (x, v, u, mass, kind,
//! origin), the last forces (a, du/dt: the first kick uses them), the time,
//! the step number and the next dt. The neighbour list is not stored: a
//! checkpoint is only taken at the end of a step after which the lists are
//! rebuilt anyway (`Simulation::next_step_rebuilds`), so the restarted run
//! builds them from the same positions as the run that wrote it.
//!
//! Written like snapshots (collective MPI-IO, one file) to `<name>.tmp`,
//! then renamed: a crash while writing leaves the previous checkpoint whole.
//! The attribute `complete` is written last. Every dataset carries a
//! `checksum` and the root attributes an `attributes_checksum`
//! (`checksum.rs`), checked on reading: a damaged file is refused, never
//! restarted from silently wrong numbers.

use super::checksum;
use super::snapshot::{create_file, rows_by_id, write_column, write_then_rename};
use super::text;
use super::verify;
use crate::domain::Domain;
use crate::particles::{Kind, Particles};
use nalgebra::SVector;
use std::path::Path;

/// Format tag stored in every checkpoint: 2 since every dataset carries a
/// `checksum` and the root the `attributes_checksum` (`checksum.rs`).
pub const FORMAT: &str = "dropmpi checkpoint 2";
/// The first format, without checksums: still read (with a warning).
const FORMAT_1: &str = "dropmpi checkpoint 1";

/// Scene sections a restart may change: they do not enter the physics
/// (how long to run, where to write, how to split, the relaxation that a
/// restart does not repeat). `units.end` likewise.
const FREE_SECTIONS: [&str; 5] = ["run", "output", "checkpoint", "decomposition", "relax"];

/// The time-stepping state beside the particles, and the domain box: the
/// cell grid is anchored at its lower corner, and a box taken from the
/// particles' extent at the restart would move the grid (and with it the
/// order of every neighbour sum).
#[derive(Clone, Debug, PartialEq)]
pub struct Clock {
    pub step: u64,
    pub time: f64,
    pub dt: f64,
    pub box_min: Vec<f64>,
    pub box_max: Vec<f64>,
}

/// A checkpoint read back: every particle (all ranks read all) and the clock.
pub struct Restart<const D: usize> {
    pub particles: Particles<D>,
    pub clock: Clock,
}

/// Per-particle values in a checkpoint: kind, origin, mass, x, v, u, a, du/dt.
const fn record_len<const D: usize>() -> usize {
    5 + 3 * D
}

/// The part of a scene that must match between a checkpoint and its
/// restart, as TOML text with the free sections removed.
pub fn physics_fingerprint(scene_toml: &toml::Table) -> String {
    let mut t = scene_toml.clone();
    for s in FREE_SECTIONS {
        t.remove(s);
    }
    if let Some(toml::Value::Table(u)) = t.get_mut("units") {
        u.remove("end");
    }
    toml::to_string(&t).unwrap_or_default()
}

/// The first key (dotted path) where two fingerprints differ, with both values.
fn first_difference(a: &toml::Value, b: &toml::Value, path: &str) -> Option<String> {
    match (a, b) {
        (toml::Value::Table(x), toml::Value::Table(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| {
                let sub = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => first_difference(p, q, &sub),
                    (Some(p), None) => Some(format!("{sub}: the checkpoint has {p}, the scene has none")),
                    (None, Some(q)) => Some(format!("{sub}: the checkpoint has none, the scene has {q}")),
                    (None, None) => None,
                }
            })
        }
        (toml::Value::Array(x), toml::Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(i, (p, q))| first_difference(p, q, &format!("{path}.{i}"))),
        _ if a == b => None,
        _ => Some(format!("{path}: the checkpoint has {a}, the scene has {b}")),
    }
}

/// Write a checkpoint collectively (every rank calls this).
pub fn write_checkpoint<const D: usize>(
    domain: &Domain,
    path: &Path,
    p: &Particles<D>,
    clock: &Clock,
    fingerprint: &str,
) -> Result<(), String> {
    write_then_rename(domain, path, |tmp| write_file(domain, tmp, p, clock, fingerprint))
}

fn write_file<const D: usize>(
    domain: &Domain,
    path: &Path,
    p: &Particles<D>,
    clock: &Clock,
    fingerprint: &str,
) -> hdf5::Result<()> {
    let rows = rows_by_id(domain, p, record_len::<D>(), |i, rec| {
        rec.push(p.kind[i] as u8 as f64);
        rec.push(p.origin[i] as f64);
        rec.push(p.mass[i]);
        rec.extend_from_slice(p.position[i].as_slice());
        rec.extend_from_slice(p.velocity[i].as_slice());
        rec.push(p.internal_energy[i]);
        rec.extend_from_slice(p.acceleration[i].as_slice());
        rec.push(p.energy_rate[i]);
    });
    domain
        .agree(rows.as_ref().map(|_| ()).map_err(String::clone))
        .map_err(hdf5::Error::from)?;
    let rows = rows.map_err(hdf5::Error::from)?;
    let file = create_file(domain, path)?;
    text::write(&file, "format", FORMAT)?;
    text::write(&file, "scene", fingerprint)?;
    file.new_attr::<u64>().create("dimension")?.write_scalar(&(D as u64))?;
    file.new_attr::<u64>().create("step")?.write_scalar(&clock.step)?;
    file.new_attr::<f64>().create("time")?.write_scalar(&clock.time)?;
    file.new_attr::<f64>().create("dt")?.write_scalar(&clock.dt)?;
    file.new_attr::<f64>()
        .shape([D])
        .create("box_min")?
        .write(&clock.box_min)?;
    file.new_attr::<f64>()
        .shape([D])
        .create("box_max")?
        .write(&clock.box_max)?;
    let group = file.create_group("particles")?;
    let (offset, n) = (rows.offset, rows.n_total);
    write_column(domain, &group, "id", n, offset, &rows.ids(), 1)?;
    let kind: Vec<u8> = rows.columns(0, 1).iter().map(|&k| k as u8).collect();
    write_column(domain, &group, "kind", n, offset, &kind, 1)?;
    let origin: Vec<i32> = rows.columns(1, 1).iter().map(|&o| o as i32).collect();
    write_column(domain, &group, "origin", n, offset, &origin, 1)?;
    write_column(domain, &group, "mass", n, offset, &rows.columns(2, 1), 1)?;
    write_column(domain, &group, "position", n, offset, &rows.columns(3, D), D)?;
    write_column(domain, &group, "velocity", n, offset, &rows.columns(3 + D, D), D)?;
    write_column(
        domain,
        &group,
        "internal_energy",
        n,
        offset,
        &rows.columns(3 + 2 * D, 1),
        1,
    )?;
    write_column(
        domain,
        &group,
        "acceleration",
        n,
        offset,
        &rows.columns(4 + 2 * D, D),
        D,
    )?;
    write_column(domain, &group, "energy_rate", n, offset, &rows.columns(4 + 3 * D, 1), 1)?;
    file.new_attr::<u64>()
        .create("attributes_checksum")?
        .write_scalar(&clock_checksum(D as u64, clock, fingerprint))?;
    // Last: a file without this mark was not finished.
    file.new_attr::<u8>().create("complete")?.write_scalar(&1u8)?;
    Ok(())
}

/// The checksum of the root attributes a restart uses (dimension, step,
/// time, dt, box corners, the scene fingerprint): a flipped bit in `time`
/// would otherwise restart at a silently wrong time.
pub(crate) fn clock_checksum(dimension: u64, clock: &Clock, fingerprint: &str) -> u64 {
    let mut words = vec![dimension, clock.step, clock.time.to_bits(), clock.dt.to_bits()];
    words.extend(clock.box_min.iter().map(|x| x.to_bits()));
    words.extend(clock.box_max.iter().map(|x| x.to_bits()));
    words.extend(fingerprint.bytes().map(u64::from));
    checksum::partial(&words, 0)
}

/// Read a checkpoint for a restart of the scene whose fingerprint is
/// `fingerprint` (every rank reads the whole file). Every way a file can be
/// wrong (not HDF5, cut short, unfinished, another scene or dimension,
/// inconsistent shapes, a checksum that does not match) is one clear message.
pub fn read_checkpoint<const D: usize>(path: &Path, fingerprint: &str) -> Result<Restart<D>, String> {
    read::<D>(path, Some(fingerprint))
}

/// The checkpoint's dimension, after its format and `complete` mark were checked.
pub(crate) fn open_checked(path: &Path) -> Result<(hdf5::File, u64, bool), String> {
    let here = path.display();
    let file = verify::open(path)?;
    let format = verify::text_attr(&file, path, "format")
        .map_err(|e| format!("{e}: not a dropmpi checkpoint (or a damaged one)"))?;
    let checksums = match format.as_str() {
        FORMAT => true,
        FORMAT_1 => false,
        _ => {
            return Err(format!(
                "{here}: not a dropmpi checkpoint (its format is {}, expected '{FORMAT}')",
                verify::quoted(&format)
            ))
        }
    };
    let complete = file.attr("complete").and_then(|a| a.read_scalar::<u8>()).unwrap_or(0);
    if complete != 1 {
        return Err(format!(
            "{here}: the checkpoint was not finished (no 'complete' mark): it was cut short"
        ));
    }
    let dimension = verify::u64_attr(&file, path, "dimension")?;
    if dimension != 2 && dimension != 3 {
        return Err(format!("{here}: attribute 'dimension' is {dimension}, not 2 or 3"));
    }
    Ok((file, dimension, checksums))
}

/// Read and check a checkpoint; with a fingerprint, it must be that scene's.
pub(crate) fn read<const D: usize>(path: &Path, fingerprint: Option<&str>) -> Result<Restart<D>, String> {
    let here = path.display();
    let (file, dimension, checksums) = open_checked(path)?;
    if dimension != D as u64 {
        return Err(format!("{here}: a {dimension}D checkpoint cannot restart a {D}D scene"));
    }
    if !checksums {
        log::warn!("{here}: an older checkpoint ('{FORMAT_1}') without checksums: its contents cannot be verified");
    }
    let stored = verify::text_attr(&file, path, "scene")?;
    let f64_attr = |name: &str| -> Result<f64, String> {
        file.attr(name)
            .and_then(|a| a.read_scalar::<f64>())
            .map_err(|e| format!("{here}: attribute '{name}': {e}"))
    };
    let corner = |name: &str| -> Result<Vec<f64>, String> {
        let v = file
            .attr(name)
            .and_then(|a| a.read_raw::<f64>())
            .map_err(|e| format!("{here}: attribute '{name}': {e}"))?;
        if v.len() == D {
            Ok(v)
        } else {
            Err(format!(
                "{here}: attribute '{name}' has {} values, expected {D}",
                v.len()
            ))
        }
    };
    let clock = Clock {
        step: verify::u64_attr(&file, path, "step")?,
        time: f64_attr("time")?,
        dt: f64_attr("dt")?,
        box_min: corner("box_min")?,
        box_max: corner("box_max")?,
    };
    if checksums {
        let stored_sum = verify::u64_attr(&file, path, "attributes_checksum")?;
        if stored_sum != clock_checksum(dimension, &clock, &stored) {
            return Err(format!(
                "{here}: the root attributes (step, time, dt, box, scene) do not match their checksum 'attributes_checksum': the file is damaged"
            ));
        }
    }
    if let Some(fingerprint) = fingerprint {
        if stored != fingerprint {
            let parse = |s: &str| s.parse::<toml::Table>().map(toml::Value::Table);
            let why = match (parse(&stored), parse(fingerprint)) {
                (Ok(a), Ok(b)) => first_difference(&a, &b, "").unwrap_or_else(|| "the scenes differ".into()),
                _ => "the scenes differ".into(),
            };
            return Err(format!(
                "{here}: comes from another scene ({why}); a restart may change only [run], [output], [checkpoint], [decomposition], [relax] and units.end"
            ));
        }
    }
    let ids: Vec<u64> = verify::dataset(&file, path, "id", 1, checksums)?;
    let n = ids.len();
    if ids.iter().enumerate().any(|(k, &id)| id != k as u64) {
        return Err(format!("{here}: the ids are not 0..{n} in row order"));
    }
    let kind: Vec<u8> = verify::dataset(&file, path, "kind", 1, checksums)?;
    let origin: Vec<i32> = verify::dataset(&file, path, "origin", 1, checksums)?;
    let mass: Vec<f64> = verify::dataset(&file, path, "mass", 1, checksums)?;
    let position: Vec<f64> = verify::dataset(&file, path, "position", D, checksums)?;
    let velocity: Vec<f64> = verify::dataset(&file, path, "velocity", D, checksums)?;
    let energy: Vec<f64> = verify::dataset(&file, path, "internal_energy", 1, checksums)?;
    let acceleration: Vec<f64> = verify::dataset(&file, path, "acceleration", D, checksums)?;
    let energy_rate: Vec<f64> = verify::dataset(&file, path, "energy_rate", 1, checksums)?;
    for (name, len, per) in [
        ("kind", kind.len(), 1),
        ("origin", origin.len(), 1),
        ("mass", mass.len(), 1),
        ("position", position.len(), D),
        ("velocity", velocity.len(), D),
        ("internal_energy", energy.len(), 1),
        ("acceleration", acceleration.len(), D),
        ("energy_rate", energy_rate.len(), 1),
    ] {
        if len != n * per {
            return Err(format!(
                "{here}: dataset particles/{name} has {} rows, the ids {n}",
                len / per
            ));
        }
    }
    let vector = |v: &[f64], i: usize| SVector::<f64, D>::from_column_slice(&v[i * D..(i + 1) * D]);
    let mut particles = Particles::<D>::default();
    for i in 0..n {
        let k = match kind[i] {
            0 => Kind::Fluid,
            1 => Kind::Wall,
            2 => Kind::Excluded,
            other => {
                return Err(format!(
                    "{here}: particle {i} has kind {other} (0 fluid, 1 wall, 2 excluded)"
                ))
            }
        };
        particles.push(
            i as u64,
            k,
            origin[i],
            mass[i],
            vector(&position, i),
            vector(&velocity, i),
            energy[i],
        );
        particles.acceleration[i] = vector(&acceleration, i);
        particles.energy_rate[i] = energy_rate[i];
    }
    Ok(Restart { particles, clock })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fingerprints_ignore_the_free_sections() {
        let a: toml::Table =
            "dimension = 2\n[run]\nsteps = 5\n[material]\nh = 2.5\n[units]\nend = \"5 ms\"\nspeed = \"1 m/s\""
                .parse()
                .unwrap();
        let b: toml::Table = "dimension = 2\n[run]\nsteps = 9\n[output]\ndir = \"x\"\n[material]\nh = 2.5\n[units]\nend = \"9 ms\"\nspeed = \"1 m/s\""
            .parse()
            .unwrap();
        assert_eq!(physics_fingerprint(&a), physics_fingerprint(&b));
        let c: toml::Table = "dimension = 2\n[material]\nh = 3.0\n[units]\nspeed = \"1 m/s\""
            .parse()
            .unwrap();
        let (fa, fc) = (physics_fingerprint(&a), physics_fingerprint(&c));
        let why = first_difference(
            &toml::Value::Table(fa.parse().unwrap()),
            &toml::Value::Table(fc.parse().unwrap()),
            "",
        );
        assert_eq!(
            why.as_deref(),
            Some("material.h: the checkpoint has 2.5, the scene has 3.0")
        );
    }
}
