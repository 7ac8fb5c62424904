//! `dropmpi verify FILE...`: is a snapshot or a checkpoint whole? Opens it,
//! checks its format tag (a snapshot's 2, or 1: before the material, the
//! version and the `unit` texts) and a checkpoint's `complete` mark, that
//! every dataset is there with the shape the others imply, and every
//! checksum (`checksum.rs`). The dataset readers here also serve `--restart`.

use super::checksum::{self, Bits};
use super::text;
use super::{checkpoint, snapshot};
use std::path::Path;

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

/// A text attribute of the file root (`text.rs`).
pub(crate) fn text_attr(file: &hdf5::File, path: &Path, name: &str) -> Result<String, String> {
    text::read(file, path, name)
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

pub(crate) fn u64_attr(file: &hdf5::File, path: &Path, name: &str) -> Result<u64, String> {
    file.attr(name)
        .and_then(|a| a.read_scalar::<u64>())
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

/// Check one file; `Ok` holds "KIND, N particles, step S".
pub fn verify_file(path: &Path) -> Result<String, String> {
    let here = path.display();
    let file = open(path)?;
    let format = text_attr(&file, path, "format").map_err(|e| {
        format!("{e}: not a dropmpi snapshot or checkpoint (or one written before checksums, or damaged)")
    })?;
    drop(file);
    if format.starts_with("dropmpi checkpoint") {
        let (_, dimension, checksums) = checkpoint::open_checked(path)?;
        if !checksums {
            return Err(format!(
                "{here}: an older checkpoint format without checksums ({}): its contents cannot be verified",
                quoted(&format)
            ));
        }
        let (n, step) = match dimension {
            2 => checkpoint::read::<2>(path, None).map(|r| (r.particles.len(), r.clock.step))?,
            _ => checkpoint::read::<3>(path, None).map(|r| (r.particles.len(), r.clock.step))?,
        };
        return Ok(format!("checkpoint, {n} particles, step {step}"));
    }
    let current = format == snapshot::FORMAT;
    if !current && format != snapshot::FORMAT_1 {
        return Err(format!(
            "{here}: format {} is neither '{}' (or '{}') nor a dropmpi checkpoint",
            quoted(&format),
            snapshot::FORMAT,
            snapshot::FORMAT_1
        ));
    }
    let file = open(path)?;
    let step = u64_attr(&file, path, "step")?;
    let dimension = u64_attr(&file, path, "dimension")?;
    if dimension != 2 && dimension != 3 {
        return Err(format!("{here}: attribute 'dimension' is {dimension}, not 2 or 3"));
    }
    let f64_attr = |name: &str| {
        file.attr(name)
            .and_then(|a| a.read_scalar::<f64>())
            .map_err(|e| format!("{here}: attribute '{name}': {e}"))
    };
    let time = f64_attr("time")?;
    let units = text_attr(&file, path, "units")?;
    let scales = match (file.attr("length_unit_m").is_ok(), file.attr("time_unit_s").is_ok()) {
        (false, false) => None,
        _ => Some((f64_attr("length_unit_m")?, f64_attr("time_unit_s")?)),
    };
    // Format 2: the material and the version (format 1 has neither).
    let material = if current {
        let mut values = [0.0; 3];
        for (v, name) in values.iter_mut().zip(snapshot::MATERIAL_ATTRIBUTES) {
            *v = f64_attr(name)?;
        }
        Some((values, text_attr(&file, path, "version")?))
    } else {
        None
    };
    let stored = u64_attr(&file, path, "attributes_checksum")?;
    let computed = snapshot::attributes_checksum(
        step,
        time,
        dimension,
        &units,
        scales,
        material.as_ref().map(|(v, version)| (*v, version.as_str())),
    );
    if stored != computed {
        return Err(format!(
            "{here}: the root attributes (step, time, dimension, units{}) do not match their checksum 'attributes_checksum': the file is damaged",
            if current { ", mass, h, H, version" } else { "" }
        ));
    }
    let d = dimension as usize;
    let ids: Vec<u64> = dataset(&file, path, "id", 1, true)?;
    let n = ids.len();
    if ids.iter().enumerate().any(|(k, &id)| id != k as u64) {
        return Err(format!("{here}: the ids are not 0..{n} in row order"));
    }
    let mut lengths = vec![
        ("kind", dataset::<u8>(&file, path, "kind", 1, true)?.len(), 1),
        ("origin", dataset::<i32>(&file, path, "origin", 1, true)?.len(), 1),
    ];
    for (name, width) in [
        ("position", d),
        ("velocity", d),
        ("density", 1),
        ("pressure", 1),
        ("temperature", 1),
        ("internal_energy", 1),
    ] {
        lengths.push((name, dataset::<f64>(&file, path, name, width, true)?.len(), width));
    }
    for (name, len, per) in lengths {
        if len != n * per {
            return Err(format!(
                "{here}: dataset particles/{name} has {} rows, the ids {n}",
                len / per
            ));
        }
    }
    if current {
        for name in snapshot::DATASETS {
            let ds = file
                .dataset(&format!("particles/{name}"))
                .map_err(|e| format!("{here}: dataset particles/{name}: {e}"))?;
            text::read(&ds, path, "unit").map_err(|e| format!("{e} (dataset particles/{name})"))?;
        }
    }
    Ok(format!("snapshot, {n} particles, step {step}"))
}
