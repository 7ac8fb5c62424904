//! `dropmpi verify FILE...`: is a snapshot or a checkpoint whole? Opens it,
//! checks its format tag (a snapshot's 2, or 1: before the material, the
//! version and the `unit` texts) and a checkpoint's `complete` mark, that
//! every dataset of its column table is there with the shape the others
//! imply, and every checksum (`checksum.rs`).

use super::columns;
use super::hdf5::{f64_attr, open, quoted, u64_attr};
use super::text;
use super::{checkpoint, snapshot};
use std::path::Path;

/// Check one file; `Ok` holds "KIND, N particles, step S".
pub fn verify_file(path: &Path) -> Result<String, String> {
    let here = path.display();
    let file = open(path)?;
    let format = text::read(&file, path, "format").map_err(|e| {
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
            2 => checkpoint::read::<2>(&crate::domain::Domain::serial(), path, None)
                .map(|r| (r.particles.len(), r.clock.step))?,
            _ => checkpoint::read::<3>(&crate::domain::Domain::serial(), path, None)
                .map(|r| (r.particles.len(), r.clock.step))?,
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
    let time = f64_attr(&file, path, "time")?;
    let units = text::read(&file, path, "units")?;
    let scales = match (file.attr("length_unit_m").is_ok(), file.attr("time_unit_s").is_ok()) {
        (false, false) => None,
        _ => Some((
            f64_attr(&file, path, "length_unit_m")?,
            f64_attr(&file, path, "time_unit_s")?,
        )),
    };
    // Format 2: the material and the version (format 1 has neither).
    let material = if current {
        let mut values = [0.0; 3];
        for (v, name) in values.iter_mut().zip(snapshot::MATERIAL_ATTRIBUTES) {
            *v = f64_attr(&file, path, name)?;
        }
        Some((values, text::read(&file, path, "version")?))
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
    let n = columns::read_table(&file, path, &snapshot::COLUMNS, dimension as usize, true)?.rows();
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
