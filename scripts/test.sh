#!/usr/bin/env bash
# The whole test suite: setup when needed, then cargo test in release mode
# (the physics tests run thousands of steps; the command-line tests call mpirun
# and h5diff), and one closing "N passed, N failed" line.
#
#   scripts/test.sh                 the suite (the stress tests in their short variants)
#   STRESS_LONG=1 scripts/test.sh   also the 10^5-step stress scene in full (+1-2 minutes)
#   . scripts/mpi-env.sh openmpi && scripts/test.sh
#                                   the suite against the MPI that the shell chose (its HDF5_DIR,
#                                   build directory and launcher, DROPMPI_MPIRUN; docs/cluster.md)
# The full stress scenes and the limits behind them: scripts/stability.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
export HDF5_DIR="${HDF5_DIR:-/usr/lib/x86_64-linux-gnu/hdf5/mpich}"
export PATH="${CARGO_HOME:-$HOME/.cargo}/bin:$PATH"
launcher="${DROPMPI_MPIRUN:-mpirun}"
if ! command -v "${launcher%% *}" >/dev/null 2>&1 || ! command -v h5diff >/dev/null 2>&1 || [ ! -d "$HDF5_DIR" ]; then
  scripts/setup.sh
fi
[ -n "${DROPMPI_MPI:-}" ] && echo "test: $DROPMPI_MPI (HDF5_DIR=$HDF5_DIR, launcher '$launcher', build in ${CARGO_TARGET_DIR:-target})"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
cargo test --release --locked -- --test-threads=2 2>&1 | tee "$log"
# One closing line for the whole suite, summed over the test binaries.
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($(i+1) ~ /^passed/) p += $i; if ($(i+1) ~ /^failed/) f += $i } }
     END { printf "%d passed, %d failed\n", p, f }' "$log"
