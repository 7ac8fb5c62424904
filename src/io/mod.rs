//! Output: parallel HDF5 snapshots and checkpoints (with content checksums),
//! their verification, the diagnostics CSV series and the run's provenance.

pub mod checkpoint;
pub mod checksum;
pub mod csv;
pub mod provenance;
pub mod snapshot;
mod text;
pub mod verify;
pub mod xdmf;
