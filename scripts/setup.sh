#!/usr/bin/env bash
# Idempotent setup on Debian 12: system packages (MPICH, parallel HDF5,
# libclang for bindgen), a release build, and `dropmpi` on PATH.
#
#   scripts/setup.sh             the above (MPICH: the default stack, CI's)
#   scripts/setup.sh --openmpi   also Open MPI and its parallel HDF5, and a second release
#                                build against them in target/openmpi (not installed; use it
#                                with `. scripts/mpi-env.sh openmpi`, docs/cluster.md)
# MPICH stays the default mpirun and mpicc either way.
set -euo pipefail
cd "$(dirname "$0")/.."
openmpi=0
case "${1:-}" in
  "") ;;
  --openmpi) openmpi=1 ;;
  *) echo "setup: unknown option '$1' (scripts/setup.sh [--openmpi])" >&2; exit 2 ;;
esac

# time: GNU time, for the peak memory per rank in scripts/bench.sh.
packages=(libmpich-dev mpich libhdf5-mpich-dev libclang-dev pkg-config hdf5-tools time)
[ "$openmpi" = 1 ] && packages+=(libopenmpi-dev openmpi-bin libhdf5-openmpi-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}"
fi

# Use MPICH's mpirun and mpicc even if another MPI is installed (installing
# Open MPI makes its own the automatic choice: of these, Debian 12 switched
# the generic MPI headers and libmpi.so, and h5pcc).
if command -v update-alternatives >/dev/null 2>&1; then
  update-alternatives --set mpi /usr/bin/mpicc.mpich >/dev/null 2>&1 || true
  update-alternatives --set mpirun /usr/bin/mpirun.mpich >/dev/null 2>&1 || true
  update-alternatives --set mpi-x86_64-linux-gnu /usr/include/x86_64-linux-gnu/mpich >/dev/null 2>&1 || true
  update-alternatives --set h5pcc /usr/bin/h5pcc.mpich >/dev/null 2>&1 || true
fi

if [ "$openmpi" = 1 ]; then
  # The Open MPI build, in its own target directory (the MPICH one follows).
  (. scripts/mpi-env.sh openmpi && cargo build --release --locked)
fi
if [ "${DROPMPI_MPI:-mpich}" != mpich ]; then
  # This shell sourced scripts/mpi-env.sh for another MPI: build for it, install nothing.
  cargo build --release --locked
  echo "setup: $DROPMPI_MPI build in ${CARGO_TARGET_DIR:-target}/release/dropmpi (not installed; the MPICH one in ~/.cargo/bin is unchanged)"
  exit 0
fi

# The MPICH flavour of parallel HDF5 (Debian installs it beside the serial one).
export HDF5_DIR="${HDF5_DIR:-/usr/lib/x86_64-linux-gnu/hdf5/mpich}"
if [ ! -d "$HDF5_DIR" ]; then
  HDF5_DIR="$(dirname "$(dirname "$(find /usr/lib -path '*hdf5/mpich/lib/libhdf5.so' 2>/dev/null | head -n1)")")"
  export HDF5_DIR
fi

cargo build --release --locked
cargo install --path . --locked --force --quiet --root "${CARGO_HOME:-$HOME/.cargo}"
echo "setup: dropmpi installed to ${CARGO_HOME:-$HOME/.cargo}/bin ($(command -v dropmpi || echo 'add it to PATH'))"
