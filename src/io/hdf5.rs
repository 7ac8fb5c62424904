//! The HDF5 helpers that snapshots and checkpoints share: creating a file
//! (collectively under MPI, in the 1.8 file format), writing it under a
//! temporary name and renaming it, collective writes of one rank's rows of
//! a dataset with its checksum, and reading files back with one clear
//! message for every way they can be wrong. Text attributes are `text.rs`;
//! which datasets a file type holds is its column table (`columns.rs`).

use super::checksum::{self, Bits};
use crate::domain::slabs::id_block;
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
    let rows = data.len() / width;
    // SAFETY: the buffer holds rows x width elements of T.
    unsafe {
        transfer_rows::<T>(
            ds,
            offset,
            rows,
            width,
            collective,
            Transfer::Write(data.as_ptr().cast()),
        )
    }
}

/// Read rows `offset..offset + rows` of a dataset of `width` columns,
/// collectively under MPI like `write_rows` (every rank calls it; a rank
/// without rows selects nothing).
fn read_rows<T: hdf5::H5Type>(
    ds: &hdf5::Dataset,
    offset: usize,
    rows: usize,
    width: usize,
    collective: bool,
) -> hdf5::Result<Vec<T>> {
    let mut data: Vec<T> = Vec::with_capacity(rows * width);
    // SAFETY: the buffer has room for rows x width elements of T, which
    // H5Dread fills (T is a plain HDF5 type: any bits it writes are valid).
    unsafe {
        transfer_rows::<T>(
            ds,
            offset,
            rows,
            width,
            collective,
            Transfer::Read(data.as_mut_ptr().cast()),
        )?;
        data.set_len(rows * width);
    }
    Ok(data)
}

/// The direction of `transfer_rows` and its buffer.
#[derive(Clone, Copy)]
enum Transfer {
    Write(*const std::ffi::c_void),
    Read(*mut std::ffi::c_void),
}

/// Move rows `offset..offset + rows` of `width` columns between the file
/// and a buffer (H5Dwrite or H5Dread), collectively when `collective`.
///
/// # Safety
/// The buffer must hold (write) or have room for (read) rows x width
/// elements of T; it is not touched when `rows` is 0.
unsafe fn transfer_rows<T: hdf5::H5Type>(
    ds: &hdf5::Dataset,
    offset: usize,
    rows: usize,
    width: usize,
    collective: bool,
    buffer: Transfer,
) -> hdf5::Result<()> {
    use hdf5::{Dataspace, Datatype, Selection};
    use hdf5_sys::h5d::{H5Dread, H5Dwrite};
    use hdf5_sys::h5p::{H5FD_mpio_xfer_t, H5Pclose, H5Pcreate, H5Pset_dxpl_mpio, H5P_CLS_DATASET_XFER};
    use hdf5_sys::h5s::H5Sselect_none;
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
    // Without rows nothing is selected: one dangling element keeps the pointer valid.
    let dangling = std::ptr::NonNull::<T>::dangling().as_ptr().cast::<std::ffi::c_void>();
    // SAFETY: the ids come from live hdf5 objects; the buffer matches the
    // memory space (the caller's promise), or nothing is selected.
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
        let (m, f) = (memory_space.id(), file_space.id());
        let status = match buffer {
            Transfer::Write(b) => H5Dwrite(
                ds.id(),
                memory_type.id(),
                m,
                f,
                transfer,
                if rows == 0 { dangling } else { b },
            ),
            Transfer::Read(b) => H5Dread(
                ds.id(),
                memory_type.id(),
                m,
                f,
                transfer,
                if rows == 0 { dangling } else { b },
            ),
        };
        H5Pclose(transfer);
        Ok(status)
    })?;
    if status < 0 {
        let verb = match buffer {
            Transfer::Write(_) => "writing",
            Transfer::Read(_) => "reading",
        };
        return Err(hdf5::Error::from(format!(
            "{verb} rows {offset}..{} of {} failed",
            offset + rows,
            ds.name()
        )));
    }
    Ok(())
}

/// Open an HDF5 file for reading, with one clear message when it cannot be.
pub(crate) fn open(path: &Path) -> Result<hdf5::File, String> {
    open_in(&Domain::serial(), path)
}

/// Open an HDF5 file for reading on every rank of `domain`: collectively
/// (MPI-IO) under MPI, so that `dataset_rows` can read each rank's block in
/// one collective transfer. Every rank opens the same file and reaches the
/// same verdict.
pub(crate) fn open_in(domain: &Domain, path: &Path) -> Result<hdf5::File, String> {
    use mpi::raw::AsRaw;
    if let Err(e) = std::fs::metadata(path) {
        return Err(format!("{}: cannot be read: {e}", path.display()));
    }
    let comm = domain.communicator().map(|c| c.as_raw());
    let mut builder = hdf5::FileBuilder::new();
    builder.with_fapl(|p| {
        if let Some(raw) = comm {
            p.mpio(raw, None);
        }
        p
    });
    builder.open(path).map_err(|e| {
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

/// A rank's block of a dataset's rows.
pub(crate) struct Block<T> {
    pub values: Vec<T>,
    /// The rows read: this rank's id block (`id_block`) of the dataset's N.
    pub rows: std::ops::Range<usize>,
    /// N, the dataset's row count.
    pub n_total: usize,
}

/// This rank's id block (`id_block`) of the N rows of dataset
/// `particles/NAME` (of `width` columns), read collectively under MPI
/// (`open_in`); N must be `n_expected` when given. Its checksum
/// is checked when `checked`: every rank sums the terms of its rows and the
/// partial sums are added over the ranks (`checksum.rs`), so the whole
/// dataset is checked though nobody reads it whole. Every rank calls this
/// and every rank returns the same verdict.
pub(crate) fn dataset_rows<T: hdf5::H5Type + Bits>(
    domain: &Domain,
    file: &hdf5::File,
    path: &Path,
    name: &str,
    width: usize,
    checked: bool,
    n_expected: Option<usize>,
) -> Result<Block<T>, String> {
    let here = path.display();
    // The shape and the attributes are the same file's on every rank: the
    // same verdict everywhere, before any collective call.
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
    let stored = if checked {
        Some(
            ds.attr(checksum::ATTRIBUTE)
                .and_then(|a| a.read_scalar::<u64>())
                .map_err(|e| format!("{here}: dataset particles/{name}: no readable checksum: {e}"))?,
        )
    } else {
        None
    };
    let n = shape[0];
    if let Some(e) = n_expected.filter(|&e| e != n) {
        return Err(format!("{here}: dataset particles/{name} has {n} rows, the ids {e}"));
    }
    let block = id_block(n as u64, domain.size as usize, domain.rank as usize);
    let rows = block.start as usize..block.end as usize;
    let read = read_rows::<T>(&ds, rows.start, rows.len(), width, domain.communicator().is_some())
        .map_err(|e| format!("{here}: dataset particles/{name} cannot be read (cut short?): {e}"));
    let values = domain.first_error(read)?;
    if let Some(stored) = stored {
        let computed = domain.global_sum_u64(checksum::partial(&values, (rows.start * width) as u64));
        if stored != computed {
            return Err(format!(
                "{here}: dataset particles/{name} does not match its checksum (stored {stored:016x}, computed {computed:016x}): the file is damaged"
            ));
        }
    }
    Ok(Block {
        values,
        rows,
        n_total: n,
    })
}
