//! Output: parallel HDF5 snapshots and checkpoints (with content checksums),
//! their verification, and the diagnostics CSV series.

pub mod checkpoint;
pub mod checksum;
pub mod csv;
pub mod snapshot;
mod text;
pub mod verify;
pub mod xdmf;
