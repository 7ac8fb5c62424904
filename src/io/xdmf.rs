//! XDMF sidecars, so that ParaView (or VisIt) opens the HDF5 snapshots:
//! `snap_<step>.xmf` beside each `snap_<step>.h5`, and `snapshots.xmf`, a
//! temporal collection of every snapshot so far, which opens the run as one
//! animation. Written by rank 0 only, after the snapshot itself, each
//! through a temporary file and a rename.
//!
//! Particles are a Polyvertex topology over the positions; every other
//! per-particle dataset of the snapshot is a node attribute. Times are the
//! reduced times of the snapshots (the snapshot attributes carry the units).

use super::columns::POSITION;
use super::snapshot::COLUMNS;
use std::path::Path;

/// The per-particle datasets of a snapshot, from its column table
/// (`snapshot::COLUMNS`): (name, components, XDMF number type, bytes).
/// Position is the geometry and comes first, then the columns after it in
/// the table, then those before it (id, kind, origin).
fn datasets(dimension: usize) -> Vec<(&'static str, usize, &'static str, usize)> {
    let at = COLUMNS.iter().position(|c| c == &POSITION).unwrap_or(0);
    COLUMNS[at..]
        .iter()
        .chain(&COLUMNS[..at])
        .map(|c| {
            let (number, bytes) = c.element.xdmf();
            (c.name, c.width.get(dimension), number, bytes)
        })
        .collect()
}

/// The `<Grid>` element of one snapshot file `h5_name` (relative to the
/// .xmf files, which sit beside it) with `n` particles at reduced `time`.
pub fn grid(h5_name: &str, n: usize, dimension: usize, time: f64, step: u64) -> String {
    let item = |name: &str, width: usize, number: &str, bytes: usize| {
        let dims = if width == 1 {
            format!("{n}")
        } else {
            format!("{n} {width}")
        };
        format!(
            "<DataItem Dimensions=\"{dims}\" NumberType=\"{number}\" Precision=\"{bytes}\" Format=\"HDF\">{h5_name}:/particles/{name}</DataItem>"
        )
    };
    let mut out = format!(
        "    <Grid Name=\"step {step}\" GridType=\"Uniform\">\n      <Time Value=\"{time:e}\"/>\n      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{n}\" NodesPerElement=\"1\"/>\n"
    );
    let geometry = if dimension == 2 { "XY" } else { "XYZ" };
    for (name, width, number, bytes) in datasets(dimension) {
        if name == POSITION.name {
            out += &format!(
                "      <Geometry GeometryType=\"{geometry}\">\n        {}\n      </Geometry>\n",
                item(name, width, number, bytes)
            );
        } else {
            let kind = if width == 1 { "Scalar" } else { "Vector" };
            out += &format!(
                "      <Attribute Name=\"{name}\" AttributeType=\"{kind}\" Center=\"Node\">\n        {}\n      </Attribute>\n",
                item(name, width, number, bytes)
            );
        }
    }
    out + "    </Grid>\n"
}

fn document(body: &str) -> String {
    format!(
        "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"3.0\">\n  <Domain>\n{body}  </Domain>\n</Xdmf>\n"
    )
}

fn write_atomically(path: &Path, text: &str) -> Result<(), String> {
    let tmp = path.with_extension("xmf.tmp");
    std::fs::write(&tmp, text).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: cannot rename: {e}", tmp.display()))
}

/// The time series of a run: every snapshot's grid, in step order.
#[derive(Default)]
pub struct Series {
    grids: Vec<(u64, String)>,
}

impl Series {
    /// The series of a restarted run: the sidecars already in `dir`. Those
    /// after the checkpoint came from the same trajectory (a restart repeats
    /// it bit for bit); the restart rewrites the ones it reaches again.
    pub fn resume(dir: &Path) -> Self {
        let mut grids = Vec::new();
        if let Ok(entries) = std::fs::read_dir(dir) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                let step = name
                    .strip_prefix("snap_")
                    .and_then(|s| s.strip_suffix(".xmf"))
                    .and_then(|s| s.parse::<u64>().ok());
                let (Some(step), Ok(text)) = (step, std::fs::read_to_string(e.path())) else {
                    continue;
                };
                if let (Some(a), Some(b)) = (text.find("    <Grid"), text.rfind("    </Grid>\n")) {
                    grids.push((step, text[a..b + "    </Grid>\n".len()].to_string()));
                }
            }
        }
        grids.sort_by_key(|g| g.0);
        Self { grids }
    }

    /// Write `snap_<step>.xmf` for a snapshot just written to `dir`, and the
    /// series `snapshots.xmf` with it.
    pub fn add(&mut self, dir: &Path, step: u64, n: usize, dimension: usize, time: f64) -> Result<(), String> {
        let h5 = format!("snap_{step:08}.h5");
        let g = grid(&h5, n, dimension, time, step);
        write_atomically(&dir.join(format!("snap_{step:08}.xmf")), &document(&g))?;
        self.grids.retain(|(s, _)| *s != step);
        self.grids.push((step, g));
        self.grids.sort_by_key(|(s, _)| *s);
        let all: String = self.grids.iter().map(|(_, g)| g.as_str()).collect();
        let series =
            format!("    <Grid Name=\"run\" GridType=\"Collection\" CollectionType=\"Temporal\">\n{all}    </Grid>\n");
        write_atomically(&dir.join("snapshots.xmf"), &document(&series))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_names_every_dataset_with_its_shape() {
        let g = grid("snap_00000010.h5", 5, 2, 0.5, 10);
        assert!(g.contains("<Time Value=\"5e-1\"/>"), "{g}");
        assert!(g.contains("GeometryType=\"XY\""));
        assert!(g.contains("<DataItem Dimensions=\"5 2\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">snap_00000010.h5:/particles/position</DataItem>"));
        assert!(g.contains(
            "Dimensions=\"5\" NumberType=\"UChar\" Precision=\"1\" Format=\"HDF\">snap_00000010.h5:/particles/kind"
        ));
        assert_eq!(g.matches("<DataItem").count(), 9);
    }
}
