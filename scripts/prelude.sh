# Sourced by the run-and-analyse scripts (validate.sh, stability.sh,
# impact-scan.sh) from the repository root: MPICH and parallel HDF5 (set up
# when missing), a release build (or $DROPMPI_BIN), and the Python of the analyses (.venv with
# numpy, h5py and matplotlib, made when missing). Sets $bin, $py and the
# array $mpirun (the launcher; another MPI: `. scripts/mpi-env.sh openmpi` first).
export HDF5_DIR="${HDF5_DIR:-/usr/lib/x86_64-linux-gnu/hdf5/mpich}"
# The launcher: DROPMPI_MPIRUN (program and flags; scripts/mpi-env.sh sets it), default mpirun.
read -ra mpirun <<< "${DROPMPI_MPIRUN:-mpirun}"
command -v "${mpirun[0]}" >/dev/null || scripts/setup.sh
# DROPMPI_BIN runs a study with a fixed binary (a copy), so that rebuilding
# the tree while a long study runs does not change it half-way.
if [ -n "${DROPMPI_BIN:-}" ]; then
  bin="$DROPMPI_BIN"
else
  cargo build --release --locked --quiet
  bin="${CARGO_TARGET_DIR:-$PWD/target}/release/dropmpi"
fi
if [ ! -x .venv/bin/python ] || ! .venv/bin/python -c "import numpy, h5py, matplotlib" 2>/dev/null; then
  python3 -m venv .venv && .venv/bin/pip install --quiet numpy h5py matplotlib
fi
py=.venv/bin/python
