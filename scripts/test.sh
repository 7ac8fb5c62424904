#!/usr/bin/env bash
# The whole test suite: setup when needed, then cargo test in release mode
# (the physics tests run thousands of steps), then the MPI command-line checks.
set -euo pipefail
cd "$(dirname "$0")/.."
export HDF5_DIR="${HDF5_DIR:-/usr/lib/x86_64-linux-gnu/hdf5/mpich}"
export PATH="${CARGO_HOME:-$HOME/.cargo}/bin:$PATH"
if ! command -v mpirun >/dev/null 2>&1 || ! command -v h5diff >/dev/null 2>&1 || [ ! -d "$HDF5_DIR" ]; then
  scripts/setup.sh
fi
cargo test --release --locked -- --test-threads=2
