//! Output: parallel HDF5 snapshots and checkpoints (with content checksums),
//! their verification, the diagnostics CSV series and the run's provenance.
//! `hdf5.rs` holds the HDF5 helpers both file types share, `columns.rs`
//! the column tables that describe their datasets; `snapshot.rs` and
//! `checkpoint.rs` hold only their formats.

pub mod checkpoint;
pub mod checksum;
pub mod columns;
pub mod csv;
pub mod hdf5;
pub mod provenance;
pub mod snapshot;
mod text;
pub mod verify;
pub mod xdmf;
