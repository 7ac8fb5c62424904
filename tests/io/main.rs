//! The io room (src/io/): whole snapshots and checkpoints verify and damaged
//! ones are refused (`files`); a restart continues bit for bit (`restart`);
//! the XDMF sidecars name what the snapshots hold (`xdmf`); runs and
//! snapshots record their provenance, material and units (`provenance`).

#[path = "../support/mod.rs"]
mod support;

mod files;
mod provenance;
mod restart;
mod xdmf;
