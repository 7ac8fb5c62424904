//! Snapshots `snap_<step>.h5`, written through parallel HDF5 (MPI-IO): every
//! rank writes its own rows of `/particles/*` into one file, in global-id
//! order (row k is particle k), so files from any rank count compare with
//! plain `h5diff`. Written to `<name>.tmp` and renamed, so a crash never
//! leaves a half-written snapshot under the final name. Every dataset
//! carries a rank-count independent `checksum` (`checksum.rs`) and a `unit`
//! text; the root the material (`mass`, `h`, `H`) and the crate `version`.
//! The datasets are the column table `COLUMNS` (`columns.rs`); the HDF5
//! work is `hdf5.rs`.

use super::checksum;
use super::columns::{self, Column, Unit, ID, INTERNAL_ENERGY, KIND, ORIGIN, POSITION, VELOCITY};
use super::hdf5::{create_file, write_then_rename};
use super::provenance::VERSION;
use super::text;
use crate::domain::Domain;
use crate::particles::Particles;
use crate::physics::Physics;
use ndarray::Array2;
use std::path::Path;

/// Format tag stored in every snapshot: 2 since the root carries the
/// material (`mass`, `h`, `H`) and the `version`, and every dataset a
/// `unit` text.
pub const FORMAT: &str = "dropmpi snapshot 2";
/// The first format with checksums (no material, version or units): still verified.
pub const FORMAT_1: &str = "dropmpi snapshot 1";

/// The checksum of a snapshot's root attributes (step, time, dimension,
/// units, the unit scales and, from format 2 on, `mass`, `h`, `H` and
/// `version`): `attributes_checksum`.
pub(crate) fn attributes_checksum(
    step: u64,
    time: f64,
    dimension: u64,
    units: &str,
    scales: Option<(f64, f64)>,
    material: Option<([f64; 3], &str)>,
) -> u64 {
    let mut words = vec![step, time.to_bits(), dimension];
    if let Some((l, t)) = scales {
        words.extend([l.to_bits(), t.to_bits()]);
    }
    words.extend(units.bytes().map(u64::from));
    if let Some((values, version)) = material {
        words.extend(values.iter().map(|v| v.to_bits()));
        words.extend(version.bytes().map(u64::from));
    }
    checksum::partial(&words, 0)
}

/// The names of the root attributes `mass`, `h` and `H`, in checksum order.
pub(crate) const MATERIAL_ATTRIBUTES: [&str; 3] = ["mass", "h", "H"];

/// The reduced density rho.
pub const DENSITY: Column = Column::scalar("density", Unit::Reduced("reduced density"));
/// The particle's vdW pressure p_s(rho, T) - a rho^2 (wall particles: 0).
pub const PRESSURE: Column = Column::scalar("pressure", Unit::Reduced("reduced pressure"));
pub const TEMPERATURE: Column = Column::scalar("temperature", Unit::Reduced("reduced temperature"));

/// The snapshot's column table: the datasets of `/particles`, in the
/// order they are written, with their widths, element types and units.
pub const COLUMNS: [Column; 9] = [
    ID,
    KIND,
    ORIGIN,
    POSITION,
    VELOCITY,
    DENSITY,
    PRESSURE,
    TEMPERATURE,
    INTERNAL_ENERGY,
];

/// The datasets of `/particles`, in the order they are written.
pub const DATASETS: [&str; 9] = columns::names(&COLUMNS);

/// The `unit` text of dataset `particles/NAME` ("none" for a name not in
/// the table); with `[units]` (metres and seconds per reduced length and
/// time) the SI value of one reduced unit where length and time fix it.
pub fn unit_text(name: &str, scales: Option<(f64, f64)>) -> String {
    COLUMNS
        .iter()
        .find(|c| c.name == name)
        .map_or(Unit::None, |c| c.unit)
        .text(scales)
}

/// Attributes stored at the file root. Nothing here may depend on the rank
/// count or the date: snapshots of any rank count are identical.
#[derive(Clone, Debug)]
pub struct SnapshotMeta {
    pub time: f64,
    pub step: u64,
    /// Metres and seconds per reduced unit, when the scene has `[units]`.
    pub length_unit_m: Option<f64>,
    pub time_unit_s: Option<f64>,
    /// The particle mass (uniform: `material.mass`).
    pub mass: f64,
    /// The short and long smoothing lengths h and H (`material.h_long`,
    /// default 2h; stored even when no long kernel is used).
    pub h: f64,
    pub h_long: f64,
}

/// Write one snapshot collectively. Every rank must call this.
pub fn write_snapshot<const D: usize>(
    domain: &Domain,
    path: &Path,
    particles: &Particles<D>,
    physics: &Physics<D>,
    meta: &SnapshotMeta,
) -> Result<(), String> {
    write_then_rename(domain, path, |tmp| write_file(domain, tmp, particles, physics, meta))
}

/// One particle's values of `column` (after its id) in a snapshot record.
fn push_values<const D: usize>(p: &Particles<D>, physics: &Physics<D>, column: &Column, i: usize, rec: &mut Vec<f64>) {
    if column == &PRESSURE {
        rec.push(if p.is_fluid(i) {
            p.pressure[i] + physics.eos.attractive_pressure(p.density[i])
        } else {
            0.0
        });
    } else if !columns::push_field(p, column.name, i, rec) {
        unreachable!("the snapshot column '{}' has no source", column.name);
    }
}

fn write_file<const D: usize>(
    domain: &Domain,
    path: &Path,
    p: &Particles<D>,
    physics: &Physics<D>,
    meta: &SnapshotMeta,
) -> hdf5::Result<()> {
    // A failed redistribution is the same on every rank only if we agree on it.
    let rows = columns::rows_by_id(domain, p, &COLUMNS, |column, i, rec| {
        push_values(p, physics, column, i, rec)
    });
    domain
        .agree(rows.as_ref().map(|_| ()).map_err(String::clone))
        .map_err(hdf5::Error::from)?;
    let rows = rows.map_err(hdf5::Error::from)?;

    let file = create_file(domain, path)?;
    text::write(&file, "format", FORMAT)?;
    let attr_f64 =
        |name: &str, value: f64| -> hdf5::Result<()> { file.new_attr::<f64>().create(name)?.write_scalar(&value) };
    attr_f64("time", meta.time)?;
    file.new_attr::<u64>().create("step")?.write_scalar(&meta.step)?;
    file.new_attr::<u64>().create("dimension")?.write_scalar(&(D as u64))?;
    let units_text = match (meta.length_unit_m, meta.time_unit_s) {
        (Some(l), Some(t)) => {
            attr_f64("length_unit_m", l)?;
            attr_f64("time_unit_s", t)?;
            format!("reduced; 1 length = {l:e} m, 1 time = {t:e} s")
        }
        _ => "reduced".to_string(),
    };
    text::write(&file, "units", &units_text)?;
    let material = [meta.mass, meta.h, meta.h_long];
    for (name, value) in MATERIAL_ATTRIBUTES.iter().zip(material) {
        attr_f64(name, value)?;
    }
    text::write(&file, "version", VERSION)?;
    let units = meta.length_unit_m.zip(meta.time_unit_s);
    file.new_attr::<u64>()
        .create("attributes_checksum")?
        .write_scalar(&attributes_checksum(
            meta.step,
            meta.time,
            D as u64,
            &units_text,
            units,
            Some((material, VERSION)),
        ))?;

    let group = file.create_group("particles")?;
    // Every dataset first, then the unit texts: the layout of the files
    // written so far.
    let datasets = columns::write_table(domain, &group, &rows)?;
    for (ds, column) in datasets.iter().zip(&COLUMNS) {
        text::write(ds, "unit", &column.unit.text(units))?;
    }
    Ok(())
}

/// Positions of a snapshot, in row (global-id) order: for tests and tools.
pub fn read_positions(path: &Path) -> hdf5::Result<Array2<f64>> {
    let file = hdf5::File::open(path)?;
    file.dataset("particles/position")?.read_2d::<f64>()
}
