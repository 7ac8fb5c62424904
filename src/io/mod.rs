//! Output: parallel HDF5 snapshots and the diagnostics CSV series.

pub mod csv;
pub mod snapshot;
