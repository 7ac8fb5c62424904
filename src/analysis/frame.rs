//! One snapshot as the analysis reads it: row k is particle k (global-id
//! order, `io/snapshot.rs`), every dataset's checksum checked.

use crate::io::columns::{read_column, ID, KIND, POSITION, VELOCITY};
use crate::io::hdf5::{f64_attr, open, u64_attr};
use crate::io::snapshot::DENSITY;
use nalgebra::SVector;
use std::path::{Path, PathBuf};

/// Metres and seconds per reduced unit, when the run has `[units]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitScales {
    pub length_m: f64,
    pub time_s: f64,
}

#[derive(Clone, Debug)]
pub struct Frame<const D: usize> {
    pub step: u64,
    pub time: f64,
    pub units: Option<UnitScales>,
    pub id: Vec<u64>,
    /// The kind codes (`particles::Kind::code`), as stored.
    pub kind: Vec<u8>,
    pub position: Vec<SVector<f64, D>>,
    pub velocity: Vec<SVector<f64, D>>,
    pub density: Vec<f64>,
}

fn vectors<const D: usize>(flat: Vec<f64>) -> Vec<SVector<f64, D>> {
    flat.chunks_exact(D).map(SVector::<f64, D>::from_column_slice).collect()
}

impl<const D: usize> Frame<D> {
    pub fn read(path: &Path) -> Result<Self, String> {
        let file = open(path)?;
        let here = path.display();
        let dimension = u64_attr(&file, path, "dimension")?;
        if dimension != D as u64 {
            return Err(format!("{here}: dimension {dimension}, the scene's is {D}"));
        }
        let time = f64_attr(&file, path, "time")?;
        let units = match (
            f64_attr(&file, path, "length_unit_m"),
            f64_attr(&file, path, "time_unit_s"),
        ) {
            (Ok(length_m), Ok(time_s)) => Some(UnitScales { length_m, time_s }),
            _ => None,
        };
        let frame = Self {
            step: u64_attr(&file, path, "step")?,
            time,
            units,
            id: read_column(&file, path, &ID, D, true)?,
            kind: read_column(&file, path, &KIND, D, true)?,
            position: vectors(read_column(&file, path, &POSITION, D, true)?),
            velocity: vectors(read_column(&file, path, &VELOCITY, D, true)?),
            density: read_column(&file, path, &DENSITY, D, true)?,
        };
        let n = frame.id.len();
        if [
            frame.kind.len(),
            frame.position.len(),
            frame.velocity.len(),
            frame.density.len(),
        ]
        .iter()
        .any(|&len| len != n)
        {
            return Err(format!("{here}: the datasets do not have the same number of rows"));
        }
        Ok(frame)
    }
}

/// The snapshots of a run, in step order.
pub fn snapshot_paths(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let folder = dir.join("snapshots");
    let entries = std::fs::read_dir(&folder).map_err(|e| format!("{}: cannot be read: {e}", folder.display()))?;
    let mut found: Vec<(u64, PathBuf)> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter_map(|p| {
            let name = p.file_name()?.to_str()?;
            let step = name.strip_prefix("snap_")?.strip_suffix(".h5")?.parse().ok()?;
            Some((step, p))
        })
        .collect();
    if found.is_empty() {
        return Err(format!("{}: no snapshot (snap_<step>.h5)", folder.display()));
    }
    found.sort();
    Ok(found.into_iter().map(|(_, p)| p).collect())
}
