//! Output: parallel HDF5 snapshots and the diagnostics CSV series.

pub mod checkpoint;
pub mod csv;
pub mod snapshot;
pub mod xdmf;
