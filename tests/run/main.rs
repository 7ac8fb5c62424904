//! The run room (src/run/, src/setup/): whole runs of the binary, for what only a
//! whole run can show: the stress scenes on 1 and 2 ranks (`stress`), the
//! fast validation cases (`validation`) and the run's health checks
//! (`health`), the set-up's early refusals and cache (`setup`). With `support::RELAX_CACHE` on, every run here shares one
//! relaxed-drop cache directory.

#[path = "../support/mod.rs"]
mod support;

mod eos;
mod film;
mod health;
mod liquid;
mod setup;
mod stress;
mod validation;
mod wetting;
