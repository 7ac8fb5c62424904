//! The HDF5 helpers that snapshots and checkpoints share: creating a file
//! (collectively under MPI, in the 1.8 file format), writing it under a
//! temporary name and renaming it, collective writes of one rank's rows of
//! a dataset with its checksum, and reading files back with one clear
//! message for every way they can be wrong. Text attributes are `text.rs`;
//! which datasets a file type holds is its column table (`columns.rs`).

use super::checksum::{self, Bits};
use crate::domain::Domain;
use ndarray::s;
use std::path::Path;

/// Create an HDF5 file (collectively under MPI) in the file format of HDF5
/// 1.8 and later: its superblock, object headers (with the attributes in
/// them) and heaps carry checksums, so HDF5 reports damaged metadata as an
/// error. In the default (1.0) format nothing is checked, and HDF5 1.10.8
/// decodes a damaged attribute message past its buffer: tests/io/files.rs's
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

/// Open an HDF5 file for reading, with one clear message when it cannot be.
pub(crate) fn open(path: &Path) -> Result<hdf5::File, String> {
    if let Err(e) = std::fs::metadata(path) {
        return Err(format!("{}: cannot be read: {e}", path.display()));
    }
    hdf5::File::open(path).map_err(|e| {
        format!(
            "{}: cannot be read as an HDF5 file (missing, cut short or not a dropmpi file): {e}",
            path.display()
        )
    })
}

/// At most 60 characters of a text from a file, for a message.
pub(crate) fn quoted(text: &str) -> String {
    let short: String = text.chars().take(60).collect();
    let short = short.replace(['\n', '\r'], " ");
    if short.len() < text.len() {
        format!("'{short}...'")
    } else {
        format!("'{short}'")
    }
}

/// The scalar `u64` attribute `name` of the file root.
pub(crate) fn u64_attr(file: &hdf5::File, path: &Path, name: &str) -> Result<u64, String> {
    file.attr(name)
        .and_then(|a| a.read_scalar::<u64>())
        .map_err(|e| format!("{}: attribute '{name}': {e}", path.display()))
}

/// The scalar `f64` attribute `name` of the file root.
pub(crate) fn f64_attr(file: &hdf5::File, path: &Path, name: &str) -> Result<f64, String> {
    file.attr(name)
        .and_then(|a| a.read_scalar::<f64>())
        .map_err(|e| format!("{}: attribute '{name}': {e}", path.display()))
}

/// Dataset `particles/NAME` of `width` columns (1: a plain column), read
/// whole, its checksum checked when `checked`.
pub(crate) fn dataset<T: hdf5::H5Type + Bits>(
    file: &hdf5::File,
    path: &Path,
    name: &str,
    width: usize,
    checked: bool,
) -> Result<Vec<T>, String> {
    let here = path.display();
    let ds = file
        .dataset(&format!("particles/{name}"))
        .map_err(|e| format!("{here}: dataset particles/{name}: {e}"))?;
    let shape = ds.shape();
    let expected_width = if width == 1 {
        shape.len() == 1
    } else {
        shape.len() == 2 && shape[1] == width
    };
    if !expected_width {
        return Err(format!(
            "{here}: dataset particles/{name} has shape {shape:?}, expected width {width}"
        ));
    }
    // Contiguous data lies inside the file: a damaged header claiming more
    // must not make us allocate it.
    let file_len = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    let bytes = shape
        .iter()
        .try_fold(std::mem::size_of::<T>() as u64, |acc, &k| acc.checked_mul(k as u64));
    if bytes.is_none_or(|b| b > file_len) {
        return Err(format!(
            "{here}: dataset particles/{name} has shape {shape:?}, more data than the file's {file_len} bytes"
        ));
    }
    let values = ds
        .read_raw::<T>()
        .map_err(|e| format!("{here}: dataset particles/{name} cannot be read (cut short?): {e}"))?;
    if checked {
        let stored = ds
            .attr(checksum::ATTRIBUTE)
            .and_then(|a| a.read_scalar::<u64>())
            .map_err(|e| format!("{here}: dataset particles/{name}: no readable checksum: {e}"))?;
        let computed = checksum::partial(&values, 0);
        if stored != computed {
            return Err(format!(
                "{here}: dataset particles/{name} does not match its checksum (stored {stored:016x}, computed {computed:016x}): the file is damaged"
            ));
        }
    }
    Ok(values)
}
