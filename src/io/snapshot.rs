//! Snapshots `snap_<step>.h5`, written through parallel HDF5 (MPI-IO): every
//! rank writes its own rows of `/particles/*` into one file, in global-id
//! order (row k is particle k), so files from any rank count compare with
//! plain `h5diff`. Written to `<name>.tmp` and renamed, so a crash never
//! leaves a half-written snapshot under the final name.

use crate::domain::Domain;
use crate::particles::Particles;
use crate::physics::Physics;
use hdf5::types::VarLenUnicode;
use ndarray::{s, Array2};
use std::path::Path;

/// Attributes stored at the file root.
#[derive(Clone, Debug)]
pub struct SnapshotMeta {
    pub time: f64,
    pub step: u64,
    /// Metres and seconds per reduced unit, when the scene has `[units]`.
    pub length_unit_m: Option<f64>,
    pub time_unit_s: Option<f64>,
}

fn create_file(domain: &Domain, path: &Path) -> hdf5::Result<hdf5::File> {
    let mut builder = hdf5::FileBuilder::new();
    if let Some(comm) = domain.communicator() {
        use mpi::raw::AsRaw;
        let raw = comm.as_raw();
        builder.with_fapl(|p| p.mpio(raw, None));
    }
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
    let tmp = path.with_extension("h5.tmp");
    write_file(domain, &tmp, particles, physics, meta).map_err(|e| format!("{}: HDF5 error: {e}", tmp.display()))?;
    if domain.is_root() {
        std::fs::rename(&tmp, path)
            .map_err(|e| format!("{}: cannot rename to {}: {e}", tmp.display(), path.display()))?;
    }
    Ok(())
}

fn write_file<const D: usize>(
    domain: &Domain,
    path: &Path,
    p: &Particles<D>,
    physics: &Physics<D>,
    meta: &SnapshotMeta,
) -> hdf5::Result<()> {
    let n_owned = p.n_owned;
    // Owned particles in id order; with one slab they are ids offset..offset+n.
    let mut order: Vec<usize> = (0..n_owned).collect();
    order.sort_unstable_by_key(|&i| p.id[i]);
    let offset = domain.row_offset(n_owned as u64) as usize;
    let n_total = domain.global_sum_u64(n_owned as u64) as usize;
    for (row, &i) in order.iter().enumerate() {
        if p.id[i] as usize != offset + row {
            return Err(hdf5::Error::from(format!(
                "rank {} owns ids that are not one contiguous block (id {} at row {})",
                domain.rank,
                p.id[i],
                offset + row
            )));
        }
    }

    let file = create_file(domain, path)?;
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
    let text: VarLenUnicode = units_text.parse().map_err(|_| hdf5::Error::from("units text"))?;
    file.new_attr::<VarLenUnicode>().create("units")?.write_scalar(&text)?;

    let group = file.create_group("particles")?;
    let rows = offset..offset + n_owned;
    macro_rules! column {
        ($name:expr, $ty:ty, $f:expr) => {{
            let data: Vec<$ty> = order.iter().map(|&i| $f(i)).collect();
            let ds = group.new_dataset::<$ty>().shape([n_total]).create($name)?;
            ds.write_slice(&data, s![rows.clone()])?;
        }};
    }
    macro_rules! vectors {
        ($name:expr, $field:expr) => {{
            let mut data = Array2::<f64>::zeros((n_owned, D));
            for (row, &i) in order.iter().enumerate() {
                for d in 0..D {
                    data[(row, d)] = $field[i][d];
                }
            }
            let ds = group.new_dataset::<f64>().shape([n_total, D]).create($name)?;
            ds.write_slice(&data, s![rows.clone(), ..])?;
        }};
    }
    column!("id", u64, |i: usize| p.id[i]);
    column!("kind", u8, |i: usize| p.kind[i] as u8);
    column!("origin", i32, |i: usize| p.origin[i]);
    vectors!("position", p.position);
    vectors!("velocity", p.velocity);
    column!("density", f64, |i: usize| p.density[i]);
    // The particle's vdW pressure p_s(rho, T) - a rho^2 (wall particles: 0).
    column!("pressure", f64, |i: usize| if p.is_fluid(i) {
        p.pressure[i] + physics.eos.attractive_pressure(p.density[i])
    } else {
        0.0
    });
    column!("temperature", f64, |i: usize| p.temperature[i]);
    column!("internal_energy", f64, |i: usize| p.internal_energy[i]);
    Ok(())
}

/// Positions of a snapshot, in row (global-id) order: for tests and tools.
pub fn read_positions(path: &Path) -> hdf5::Result<Array2<f64>> {
    let file = hdf5::File::open(path)?;
    file.dataset("particles/position")?.read_2d::<f64>()
}
