//! Snapshots `snap_<step>.h5`, written through parallel HDF5 (MPI-IO): every
//! rank writes its own rows of `/particles/*` into one file, in global-id
//! order (row k is particle k), so files from any rank count compare with
//! plain `h5diff`. Written to `<name>.tmp` and renamed, so a crash never
//! leaves a half-written snapshot under the final name. Every dataset
//! carries a rank-count independent `checksum` (`checksum.rs`) and a `unit`
//! text; the root the material (`mass`, `h`, `H`) and the crate `version`.

use super::checksum::{self, Bits};
use super::provenance::VERSION;
use super::text;
use crate::domain::slabs::{id_block, id_block_owner};
use crate::domain::Domain;
use crate::particles::{Kind, Particles};
use crate::physics::Physics;
use ndarray::{s, Array2};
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

/// The datasets of `/particles`, in the order they are written.
pub const DATASETS: [&str; 9] = [
    "id",
    "kind",
    "origin",
    "position",
    "velocity",
    "density",
    "pressure",
    "temperature",
    "internal_energy",
];

/// The `unit` text of dataset `particles/NAME`; with `[units]` (metres and
/// seconds per reduced length and time) the SI value of one reduced unit
/// where length and time fix it.
pub fn unit_text(name: &str, scales: Option<(f64, f64)>) -> String {
    let kinds = format!(
        "none; {} fluid, {} wall, {} excluded",
        Kind::Fluid as u8,
        Kind::Wall as u8,
        Kind::Excluded as u8
    );
    let (base, si) = match name {
        "position" => ("reduced length", scales.map(|(l, _)| format!("{l:e} m"))),
        "velocity" => ("reduced velocity", scales.map(|(l, t)| format!("{:e} m/s", l / t))),
        "internal_energy" => (
            "reduced energy per mass",
            scales.map(|(l, t)| format!("{:e} J/kg", (l / t) * (l / t))),
        ),
        "density" => ("reduced density", None),
        "pressure" => ("reduced pressure", None),
        "temperature" => ("reduced temperature", None),
        "kind" => (kinds.as_str(), None),
        _ => ("none", None),
    };
    match si {
        Some(si) => format!("{base}; 1 = {si}"),
        None => base.to_string(),
    }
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

/// Create an HDF5 file (collectively under MPI) in the file format of HDF5
/// 1.8 and later: its superblock, object headers (with the attributes in
/// them) and heaps carry checksums, so HDF5 reports damaged metadata as an
/// error. In the default (1.0) format nothing is checked, and HDF5 1.10.8
/// decodes a damaged attribute message past its buffer: tests/files.rs's
/// byte scans found a segfault in `H5Aopen` (a flipped byte of a dataspace
/// size in a checksum attribute's header).
pub(crate) fn create_file(domain: &Domain, path: &Path) -> hdf5::Result<hdf5::File> {
    use mpi::raw::AsRaw;
    let comm = domain.communicator().map(|c| c.as_raw());
    let mut builder = hdf5::FileBuilder::new();
    builder.with_fapl(|p| {
        p.libver_v18();
        if let Some(raw) = comm {
            p.mpio(raw, None);
        }
        p
    });
    builder.create(path)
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

/// Write an HDF5 file collectively to `<path>.tmp` with `write`, then rename
/// it to `path` (root only, after every rank closed it): a crash while
/// writing never leaves a half-written file under the final name.
pub(crate) fn write_then_rename(
    domain: &Domain,
    path: &Path,
    write: impl FnOnce(&Path) -> hdf5::Result<()>,
) -> Result<(), String> {
    let tmp = path.with_extension("h5.tmp");
    write(&tmp).map_err(|e| format!("{}: HDF5 error: {e}", tmp.display()))?;
    if domain.is_root() {
        std::fs::rename(&tmp, path)
            .map_err(|e| format!("{}: cannot rename to {}: {e}", tmp.display(), path.display()))?;
    }
    Ok(())
}

/// Per-particle values in global-id order, for the rows one rank writes: a
/// contiguous block of ids (`id_block`), so that each rank writes one slab of
/// every dataset and nobody gathers all particles.
pub(crate) struct IdRows {
    /// First row (= first id) of the block and the total row count.
    pub offset: usize,
    pub n_total: usize,
    /// `width` values per row, rows in id order.
    pub values: Vec<f64>,
    pub width: usize,
}

impl IdRows {
    pub fn rows(&self) -> usize {
        self.values.len() / self.width.max(1)
    }

    pub fn ids(&self) -> Vec<u64> {
        (self.offset as u64..(self.offset + self.rows()) as u64).collect()
    }

    /// Columns `first..first + count` of every row, flattened row-major.
    pub fn columns(&self, first: usize, count: usize) -> Vec<f64> {
        self.values
            .chunks_exact(self.width)
            .flat_map(|r| r[first..first + count].iter().copied())
            .collect()
    }
}

/// Send every owned particle's `width` values (`fill` pushes them) to the
/// rank that writes its row, and check that the ids are 0..N exactly once.
pub(crate) fn rows_by_id<const D: usize>(
    domain: &Domain,
    p: &Particles<D>,
    width: usize,
    fill: impl Fn(usize, &mut Vec<f64>),
) -> Result<IdRows, String> {
    let n_total = domain.global_sum_u64(p.n_owned as u64);
    let ranks = domain.size as usize;
    let mut out = vec![Vec::new(); ranks];
    let mut local = Vec::new();
    for i in 0..p.n_owned {
        let writer = id_block_owner(n_total, ranks, p.id[i]);
        let rec = if writer == domain.rank as usize {
            &mut local
        } else {
            &mut out[writer]
        };
        rec.push(f64::from_bits(p.id[i]));
        let before = rec.len();
        fill(i, rec);
        debug_assert_eq!(rec.len() - before, width, "fill pushes width values");
    }
    let mut all = domain.exchange(&out, None);
    all.extend_from_slice(&local);
    let mut records: Vec<&[f64]> = all.chunks_exact(width + 1).collect();
    records.sort_unstable_by_key(|r| r[0].to_bits());
    let block = id_block(n_total, ranks, domain.rank as usize);
    let expected = (block.end - block.start) as usize;
    let mut values = Vec::with_capacity(expected * width);
    for (k, r) in records.iter().enumerate() {
        let id = r[0].to_bits();
        if id != block.start + k as u64 {
            return Err(format!(
                "rank {}: the particle ids are not 0..{n_total} exactly once (expected id {} in row {}, found {id})",
                domain.rank,
                block.start + k as u64,
                block.start + k as u64
            ));
        }
        values.extend_from_slice(&r[1..]);
    }
    if records.len() != expected {
        return Err(format!(
            "rank {}: {} rows arrived for the id block {block:?} of {expected}",
            domain.rank,
            records.len()
        ));
    }
    Ok(IdRows {
        offset: block.start as usize,
        n_total: n_total as usize,
        values,
        width,
    })
}

/// Values per particle in a snapshot: kind, origin, x, v, rho, p, T, u.
const fn record_len<const D: usize>() -> usize {
    6 + 2 * D
}

fn redistribute<const D: usize>(domain: &Domain, p: &Particles<D>, physics: &Physics<D>) -> Result<IdRows, String> {
    rows_by_id(domain, p, record_len::<D>(), |i, rec| {
        rec.push(p.kind[i] as u8 as f64);
        rec.push(p.origin[i] as f64);
        rec.extend_from_slice(p.position[i].as_slice());
        rec.extend_from_slice(p.velocity[i].as_slice());
        rec.push(p.density[i]);
        // The particle's vdW pressure p_s(rho, T) - a rho^2 (wall particles: 0).
        rec.push(if p.is_fluid(i) {
            p.pressure[i] + physics.eos.attractive_pressure(p.density[i])
        } else {
            0.0
        });
        rec.push(p.temperature[i]);
        rec.push(p.internal_energy[i]);
    })
}

fn write_file<const D: usize>(
    domain: &Domain,
    path: &Path,
    p: &Particles<D>,
    physics: &Physics<D>,
    meta: &SnapshotMeta,
) -> hdf5::Result<()> {
    // A failed redistribution is the same on every rank only if we agree on it.
    let rows = redistribute(domain, p, physics);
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
    let (offset, n_total) = (rows.offset, rows.n_total);
    let mut datasets = vec![
        write_column(domain, &group, "id", n_total, offset, &rows.ids(), 1)?,
        {
            let kind: Vec<u8> = rows.columns(0, 1).iter().map(|&k| k as u8).collect();
            write_column(domain, &group, "kind", n_total, offset, &kind, 1)?
        },
        {
            let origin: Vec<i32> = rows.columns(1, 1).iter().map(|&o| o as i32).collect();
            write_column(domain, &group, "origin", n_total, offset, &origin, 1)?
        },
        write_column(domain, &group, "position", n_total, offset, &rows.columns(2, D), D)?,
        write_column(domain, &group, "velocity", n_total, offset, &rows.columns(2 + D, D), D)?,
    ];
    for (k, name) in DATASETS[5..].iter().enumerate() {
        datasets.push(write_column(
            domain,
            &group,
            name,
            n_total,
            offset,
            &rows.columns(2 + 2 * D + k, 1),
            1,
        )?);
    }
    for (ds, name) in datasets.iter().zip(DATASETS) {
        text::write(ds, "unit", &unit_text(name, units))?;
    }
    Ok(())
}

/// Create dataset `name` of `n_total` rows and `width` columns (1: a plain
/// column) in `group`, write this rank's rows from `offset`, and attach the
/// dataset's checksum (`checksum.rs`: this rank's partial sum, summed over
/// the ranks, so every rank writes the same value). Collective. Returns
/// the dataset, for further attributes.
pub(crate) fn write_column<T: hdf5::H5Type + Bits>(
    domain: &Domain,
    group: &hdf5::Group,
    name: &str,
    n_total: usize,
    offset: usize,
    data: &[T],
    width: usize,
) -> hdf5::Result<hdf5::Dataset> {
    let ds = if width == 1 {
        group.new_dataset::<T>().shape([n_total]).create(name)?
    } else {
        group.new_dataset::<T>().shape([n_total, width]).create(name)?
    };
    write_rows(&ds, offset, data, width, domain.communicator().is_some())?;
    let sum = domain.global_sum_u64(checksum::partial(data, (offset * width) as u64));
    ds.new_attr::<u64>().create(checksum::ATTRIBUTE)?.write_scalar(&sum)?;
    Ok(ds)
}

/// Write this rank's rows `offset..offset + data.len() / width` of a dataset
/// of `width` columns (1: a column). With MPI the transfer is collective
/// (every rank calls it, a rank without rows selects nothing), so MPI-IO
/// can aggregate the ranks' pieces into large writes.
fn write_rows<T: hdf5::H5Type>(
    ds: &hdf5::Dataset,
    offset: usize,
    data: &[T],
    width: usize,
    collective: bool,
) -> hdf5::Result<()> {
    use hdf5::{Dataspace, Datatype, Selection};
    use hdf5_sys::h5d::H5Dwrite;
    use hdf5_sys::h5p::{H5FD_mpio_xfer_t, H5Pclose, H5Pcreate, H5Pset_dxpl_mpio, H5P_CLS_DATASET_XFER};
    use hdf5_sys::h5s::H5Sselect_none;
    let rows = data.len() / width;
    let full = ds.space()?;
    let (file_space, memory_space) = if rows == 0 {
        let memory = Dataspace::try_new(1)?;
        // SAFETY: both ids belong to dataspaces alive in this scope.
        if hdf5::sync::sync(|| unsafe { H5Sselect_none(full.id()) < 0 || H5Sselect_none(memory.id()) < 0 }) {
            return Err(hdf5::Error::from("cannot select no rows"));
        }
        (full, memory)
    } else if width == 1 {
        (full.select(offset..offset + rows)?, Dataspace::try_new(rows)?)
    } else {
        (
            full.select(Selection::try_from(s![offset..offset + rows, ..])?)?,
            Dataspace::try_new((rows, width))?,
        )
    };
    let memory_type = Datatype::from_type::<T>()?;
    // One element even without rows, so the pointer is valid.
    let buffer: *const T = if rows == 0 {
        std::ptr::NonNull::dangling().as_ptr()
    } else {
        data.as_ptr()
    };
    // SAFETY: the ids come from live hdf5 objects; the buffer holds
    // rows x width elements of T, matching the memory space (or none is read).
    // Under the hdf5 crate's lock, like its own calls: HDF5 is not
    // thread-safe, and two threads writing files at once (tests running
    // scenes in-process) crashed it.
    let status = hdf5::sync::sync(|| unsafe {
        let transfer = H5Pcreate(*H5P_CLS_DATASET_XFER);
        if transfer < 0 {
            return Err(hdf5::Error::from("cannot create a transfer property list"));
        }
        if collective && H5Pset_dxpl_mpio(transfer, H5FD_mpio_xfer_t::H5FD_MPIO_COLLECTIVE) < 0 {
            H5Pclose(transfer);
            return Err(hdf5::Error::from("cannot request a collective MPI-IO transfer"));
        }
        let status = H5Dwrite(
            ds.id(),
            memory_type.id(),
            memory_space.id(),
            file_space.id(),
            transfer,
            buffer.cast(),
        );
        H5Pclose(transfer);
        Ok(status)
    })?;
    if status < 0 {
        return Err(hdf5::Error::from(format!(
            "writing rows {offset}..{} of {} failed",
            offset + rows,
            ds.name()
        )));
    }
    Ok(())
}

/// Positions of a snapshot, in row (global-id) order: for tests and tools.
pub fn read_positions(path: &Path) -> hdf5::Result<Array2<f64>> {
    let file = hdf5::File::open(path)?;
    file.dataset("particles/position")?.read_2d::<f64>()
}
