//! Checkpoints: every evolving quantity of a run, in global-id order, so
//! that `dropmpi SCENE --restart CHECKPOINT` continues bit for bit on any
//! rank count.
//!
//! What a step needs from the last one is the state (x, v, u, mass, kind,
//! origin), the last forces (a, du/dt: the first kick uses them), the time,
//! the step number and the next dt. The neighbour list is not stored, but
//! the positions it was built from are (`list_position`): the order of a
//! list depends on them, so the restart builds its lists from those
//! positions, then puts the particles where they are. A checkpoint can so
//! be taken at the end of any step (a SIGTERM's at the next one), not only
//! before a rebuild, and it never changes the trajectory of the run.
//!
//! Written like snapshots (collective MPI-IO, one file) to `<name>.tmp`,
//! then renamed: a crash while writing leaves the previous checkpoint whole.
//! The attribute `complete` is written last. Every dataset carries a
//! `checksum` and the root attributes an `attributes_checksum`
//! (`checksum.rs`), checked on reading: a damaged file is refused, never
//! restarted from silently wrong numbers. The datasets are the column
//! table `COLUMNS` (`columns.rs`); the HDF5 work is `hdf5.rs`.

use super::checksum;
use super::columns::{self, Column, Unit, ID, INTERNAL_ENERGY, KIND, ORIGIN, POSITION, VELOCITY};
use super::hdf5::{create_file, f64_attr, open_in, quoted, u64_attr, write_then_rename};
use super::text;
use crate::domain::Domain;
use crate::particles::{Kind, Particles};
use nalgebra::SVector;
use std::path::Path;

/// Format tag stored in every checkpoint: 3 since it stores the positions
/// the neighbour lists were built from (`LIST_POSITION`); 2 added a
/// `checksum` to every dataset and the `attributes_checksum` to the root
/// (`checksum.rs`).
pub const FORMAT: &str = "dropmpi checkpoint 3";
/// Format 2: no `list_position` (it was written only before a rebuild, so
/// the lists are built from the stored positions). Still read.
const FORMAT_2: &str = "dropmpi checkpoint 2";
/// The first format, without checksums either: still read (with a warning).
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
    /// Does the next step rebuild the lists? The run decided it from
    /// what a restart cannot see again (the particles it excluded in the
    /// step), so it is stored (`rebuilds_next`; formats 1 and 2: always).
    pub rebuild_next: bool,
}

/// A checkpoint read back: this rank's id block of the particles (every
/// particle in a serial domain), with their last accelerations and du/dt,
/// the clock, and the file's particle count.
pub struct Restart<const D: usize> {
    pub particles: Particles<D>,
    /// Where each of `particles` was when the lists in use were built, or
    /// None (formats 1 and 2): the lists are rebuilt at the next step.
    pub list_position: Option<Vec<SVector<f64, D>>>,
    pub clock: Clock,
    pub n_total: u64,
}

/// The particle mass.
pub const MASS: Column = Column::scalar("mass", Unit::Reduced("reduced mass"));
/// The acceleration of the last force evaluation (the first kick uses it).
pub const ACCELERATION: Column = Column::vector("acceleration", Unit::Reduced("reduced acceleration"));
/// du/dt of the last force evaluation.
pub const ENERGY_RATE: Column = Column::scalar("energy_rate", Unit::Reduced("reduced energy per mass and time"));
/// The position of the particle when the neighbour lists in use were built.
pub const LIST_POSITION: Column = Column::vector("list_position", Unit::Reduced("reduced length"));

/// The checkpoint's column table: the datasets of `/particles`, in the
/// order they are written. Checkpoints store no `unit` texts (formats 2
/// and 3 have none): the units here document the columns.
pub const COLUMNS: [Column; 10] = [
    ID,
    KIND,
    ORIGIN,
    MASS,
    POSITION,
    VELOCITY,
    INTERNAL_ENERGY,
    ACCELERATION,
    ENERGY_RATE,
    LIST_POSITION,
];

/// The columns of formats 1 and 2: all but the last, `list_position`.
const COLUMNS_2: &[Column] = COLUMNS.split_at(COLUMNS.len() - 1).0;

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

/// Write a checkpoint collectively (every rank calls this). `list_position`:
/// where each owned particle was when the lists in use were built.
pub fn write_checkpoint<const D: usize>(
    domain: &Domain,
    path: &Path,
    p: &Particles<D>,
    list_position: &[SVector<f64, D>],
    clock: &Clock,
    fingerprint: &str,
) -> Result<(), String> {
    assert_eq!(
        list_position.len(),
        p.n_owned,
        "a list position for every owned particle"
    );
    write_then_rename(domain, path, |tmp| {
        write_file(domain, tmp, p, list_position, clock, fingerprint)
    })
}

fn write_file<const D: usize>(
    domain: &Domain,
    path: &Path,
    p: &Particles<D>,
    list_position: &[SVector<f64, D>],
    clock: &Clock,
    fingerprint: &str,
) -> hdf5::Result<()> {
    let rows = columns::rows_by_id(domain, p, &COLUMNS, |column, i, rec| {
        if *column == LIST_POSITION {
            rec.extend_from_slice(list_position[i].as_slice());
        } else if !columns::push_field(p, column.name, i, rec) {
            unreachable!("the checkpoint column '{}' has no source", column.name);
        }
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
    file.new_attr::<u8>()
        .create("rebuilds_next")?
        .write_scalar(&u8::from(clock.rebuild_next))?;
    let group = file.create_group("particles")?;
    columns::write_table(domain, &group, &rows)?;
    file.new_attr::<u64>()
        .create("attributes_checksum")?
        .write_scalar(&clock_checksum(D as u64, clock, fingerprint, true))?;
    // Last: a file without this mark was not finished.
    file.new_attr::<u8>().create("complete")?.write_scalar(&1u8)?;
    Ok(())
}

/// The checksum of the root attributes a restart uses (dimension, step,
/// time, dt, box corners, `rebuilds_next` from format 3 on, the scene
/// fingerprint): a flipped bit in `time` would otherwise restart at a
/// silently wrong time.
pub(crate) fn clock_checksum(dimension: u64, clock: &Clock, fingerprint: &str, format_3: bool) -> u64 {
    let mut words = vec![dimension, clock.step, clock.time.to_bits(), clock.dt.to_bits()];
    words.extend(clock.box_min.iter().map(|x| x.to_bits()));
    words.extend(clock.box_max.iter().map(|x| x.to_bits()));
    if format_3 {
        words.push(u64::from(clock.rebuild_next));
    }
    words.extend(fingerprint.bytes().map(u64::from));
    checksum::partial(&words, 0)
}

/// Read a checkpoint for a restart of the scene whose fingerprint is
/// `fingerprint`: each rank of `domain` reads its id block of the rows
/// (collective hyperslab reads), and the particles then migrate to their
/// slabs (`Simulation::new`). Every way a file can be wrong (not HDF5, cut
/// short, unfinished, another scene or dimension, inconsistent shapes, a
/// checksum that does not match) is one clear message, the same on every
/// rank.
pub fn read_checkpoint<const D: usize>(domain: &Domain, path: &Path, fingerprint: &str) -> Result<Restart<D>, String> {
    read::<D>(domain, path, Some(fingerprint))
}

/// The checkpoint's dimension, after its format and `complete` mark were checked.
pub(crate) fn open_checked(path: &Path) -> Result<(hdf5::File, u64, bool), String> {
    open_checked_in(&Domain::serial(), path)
}

/// `open_checked`, the file opened on every rank of `domain` (`open_in`).
fn open_checked_in(domain: &Domain, path: &Path) -> Result<(hdf5::File, u64, bool), String> {
    let here = path.display();
    let file = open_in(domain, path)?;
    let format =
        text::read(&file, path, "format").map_err(|e| format!("{e}: not a dropmpi checkpoint (or a damaged one)"))?;
    let checksums = match format.as_str() {
        FORMAT | FORMAT_2 => true,
        FORMAT_1 => false,
        _ => {
            return Err(format!(
                "{here}: not a dropmpi checkpoint (its format is {}, expected '{FORMAT}')",
                quoted(&format)
            ))
        }
    };
    let complete = file.attr("complete").and_then(|a| a.read_scalar::<u8>()).unwrap_or(0);
    if complete != 1 {
        return Err(format!(
            "{here}: the checkpoint was not finished (no 'complete' mark): it was cut short"
        ));
    }
    let dimension = u64_attr(&file, path, "dimension")?;
    if dimension != 2 && dimension != 3 {
        return Err(format!("{here}: attribute 'dimension' is {dimension}, not 2 or 3"));
    }
    Ok((file, dimension, checksums))
}

/// Read and check a checkpoint, this rank's id block of it; with a
/// fingerprint, it must be that scene's.
pub(crate) fn read<const D: usize>(
    domain: &Domain,
    path: &Path,
    fingerprint: Option<&str>,
) -> Result<Restart<D>, String> {
    let here = path.display();
    let (file, dimension, checksums) = open_checked_in(domain, path)?;
    if dimension != D as u64 {
        return Err(format!("{here}: a {dimension}D checkpoint cannot restart a {D}D scene"));
    }
    if !checksums && domain.is_root() {
        log::warn!("{here}: an older checkpoint ('{FORMAT_1}') without checksums: its contents cannot be verified");
    }
    let stored = text::read(&file, path, "scene")?;
    let format_3 = text::read(&file, path, "format")? == FORMAT;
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
        step: u64_attr(&file, path, "step")?,
        time: f64_attr(&file, path, "time")?,
        dt: f64_attr(&file, path, "dt")?,
        box_min: corner("box_min")?,
        box_max: corner("box_max")?,
        rebuild_next: !format_3
            || file
                .attr("rebuilds_next")
                .and_then(|a| a.read_scalar::<u8>())
                .map_err(|e| format!("{here}: attribute 'rebuilds_next': {e}"))?
                != 0,
    };
    if checksums {
        let stored_sum = u64_attr(&file, path, "attributes_checksum")?;
        if stored_sum != clock_checksum(dimension, &clock, &stored, format_3) {
            return Err(format!(
                "{here}: the root attributes (step, time, dt, box, rebuilds_next, scene) do not match their checksum 'attributes_checksum': the file is damaged"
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
    let table_of_format: &'static [Column] = if format_3 { &COLUMNS } else { COLUMNS_2 };
    let mut table = columns::read_table_block(domain, &file, path, table_of_format, D, checksums)?;
    let (n, first) = (table.rows(), table.block.start);
    let kind: Vec<u8> = table.take(&KIND);
    let origin: Vec<i32> = table.take(&ORIGIN);
    let mass: Vec<f64> = table.take(&MASS);
    let position: Vec<f64> = table.take(&POSITION);
    let velocity: Vec<f64> = table.take(&VELOCITY);
    let energy: Vec<f64> = table.take(&INTERNAL_ENERGY);
    let acceleration: Vec<f64> = table.take(&ACCELERATION);
    let energy_rate: Vec<f64> = table.take(&ENERGY_RATE);
    let list_position: Option<Vec<f64>> = format_3.then(|| table.take(&LIST_POSITION));
    let vector = |v: &[f64], i: usize| SVector::<f64, D>::from_column_slice(&v[i * D..(i + 1) * D]);
    let mut particles = Particles::<D>::default();
    let mut bad_kind = None;
    for i in 0..n {
        let Some(k) = Kind::from_code(kind[i]) else {
            bad_kind = Some(format!(
                "{here}: particle {} has kind {} ({})",
                first + i,
                kind[i],
                Kind::code_list()
            ));
            break;
        };
        particles.push(
            (first + i) as u64,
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
    // The first bad kind of the lowest rank that found one: the lowest id.
    domain.first_error(bad_kind.map_or(Ok(()), Err))?;
    Ok(Restart {
        particles,
        list_position: list_position.map(|v| (0..n).map(|i| vector(&v, i)).collect()),
        clock,
        n_total: table.n_total as u64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three particles (fluid, wall, excluded) written to a checkpoint in
    /// the temporary directory; its path and the particles.
    fn three_particles(name: &str) -> (std::path::PathBuf, Particles<2>) {
        let mut p = Particles::<2>::default();
        for (k, kind) in Kind::ALL.into_iter().enumerate() {
            let x = SVector::<f64, 2>::new(k as f64, -0.5 * k as f64);
            p.push(k as u64, kind, k as i32 - 1, 1.25, x, -x, 0.5 + k as f64);
            p.acceleration[k] = SVector::<f64, 2>::new(0.1, k as f64);
            p.energy_rate[k] = -0.25 * k as f64;
        }
        let list_position: Vec<_> = p.position.iter().map(|x| x * 0.5).collect();
        let path = std::env::temp_dir().join(format!("dropmpi-{name}-{}.h5", std::process::id()));
        write_checkpoint(
            &Domain::serial(),
            &path,
            &p,
            &list_position,
            &three_clock(),
            "dimension = 2\n",
        )
        .unwrap();
        (path, p)
    }

    /// The clock `three_particles` writes.
    fn three_clock() -> Clock {
        Clock {
            step: 7,
            time: 0.07,
            dt: 0.01,
            box_min: vec![-1.0, -2.0],
            box_max: vec![3.0, 4.0],
            rebuild_next: false,
        }
    }

    #[test]
    fn a_checkpoint_reads_back_every_column() {
        let (path, p) = three_particles("columns");
        let back = read_checkpoint::<2>(&Domain::serial(), &path, "dimension = 2\n");
        std::fs::remove_file(&path).unwrap();
        let back = back.unwrap();
        assert_eq!(back.clock.step, 7);
        let q = back.particles;
        assert_eq!((q.id, q.kind, q.origin, q.mass), (p.id, p.kind, p.origin, p.mass));
        assert_eq!((&q.position, &q.velocity), (&p.position, &p.velocity));
        assert_eq!((q.internal_energy, q.energy_rate), (p.internal_energy, p.energy_rate));
        assert_eq!(q.acceleration, p.acceleration);
        let halves: Vec<_> = p.position.iter().map(|x| x * 0.5).collect();
        assert_eq!(back.list_position, Some(halves));
    }

    /// A format-2 file (no `list_position`) still restarts: its lists are
    /// then built from the stored positions.
    #[test]
    fn a_format_2_checkpoint_reads_without_list_positions() {
        assert_eq!(
            COLUMNS.last(),
            Some(&LIST_POSITION),
            "format 2's columns are all but the last"
        );
        let (path, p) = three_particles("format2");
        {
            let file = hdf5::File::open_rw(&path).unwrap();
            file.unlink("particles/list_position").unwrap();
            for attribute in ["format", "rebuilds_next"] {
                let name = std::ffi::CString::new(attribute).unwrap();
                // SAFETY: the file id is open for as long as `file` lives, and
                // `name` is a NUL-terminated attribute name of it.
                let deleted = hdf5::sync::sync(|| unsafe { hdf5_sys::h5a::H5Adelete(file.id(), name.as_ptr()) });
                assert!(deleted >= 0, "attribute {attribute} could not be deleted");
            }
            text::write(&file, "format", FORMAT_2).unwrap();
            // Format 2's checksum of the root attributes has no rebuilds_next.
            let sum = clock_checksum(2, &three_clock(), "dimension = 2\n", false);
            file.attr("attributes_checksum").unwrap().write_scalar(&sum).unwrap();
        }
        let back = read_checkpoint::<2>(&Domain::serial(), &path, "dimension = 2\n");
        std::fs::remove_file(&path).unwrap();
        let back = back.unwrap();
        assert_eq!(back.particles.position, p.position);
        assert_eq!(back.list_position, None);
        assert!(back.clock.rebuild_next, "format 2 was written before a rebuild");
    }

    #[test]
    fn an_unknown_kind_code_is_refused() {
        let (path, _) = three_particles("kind");
        {
            // Kind code 7 with a matching checksum: only the code is wrong.
            let file = hdf5::File::open_rw(&path).unwrap();
            let ds = file.dataset("particles/kind").unwrap();
            let codes = [0u8, 7, 1];
            ds.write(&codes[..]).unwrap();
            let sum = checksum::partial(&codes, 0);
            ds.attr(checksum::ATTRIBUTE).unwrap().write_scalar(&sum).unwrap();
        }
        let result = read_checkpoint::<2>(&Domain::serial(), &path, "dimension = 2\n").map(|_| ());
        std::fs::remove_file(&path).unwrap();
        assert_eq!(
            result,
            Err(format!(
                "{}: particle 1 has kind 7 (0 fluid, 1 wall, 2 excluded)",
                path.display()
            ))
        );
    }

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
