//! The scene room (src/scene/): scenes generated and mutated at random
//! through parse, validate and the initial-state checks (`fuzz`), the
//! initial lattice's density (`init`), the wall's barrier (`wall`) and
//! the ranges of `[shifting]` (`shifting`).
//! The command-line contract for bad scenes (one line, exit 2) is in
//! tests/cli.

#[path = "../support/mod.rs"]
mod support;

mod fuzz;
mod init;
mod shifting;
mod shipped;
mod wall;
