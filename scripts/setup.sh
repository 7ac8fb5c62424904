#!/usr/bin/env bash
# Idempotent setup on Debian 12: system packages (MPICH, parallel HDF5,
# libclang for bindgen), a release build, and `dropmpi` on PATH.
set -euo pipefail
cd "$(dirname "$0")/.."

# time: GNU time, for the peak memory per rank in scripts/bench.sh.
packages=(libmpich-dev mpich libhdf5-mpich-dev libclang-dev pkg-config hdf5-tools time)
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

# The MPICH flavour of parallel HDF5 (Debian installs it beside the serial one).
export HDF5_DIR="${HDF5_DIR:-/usr/lib/x86_64-linux-gnu/hdf5/mpich}"
if [ ! -d "$HDF5_DIR" ]; then
  HDF5_DIR="$(dirname "$(dirname "$(find /usr/lib -path '*hdf5/mpich/lib/libhdf5.so' 2>/dev/null | head -n1)")")"
  export HDF5_DIR
fi
# Use MPICH's mpirun and mpicc even if another MPI is installed.
if command -v update-alternatives >/dev/null 2>&1; then
  update-alternatives --set mpi /usr/bin/mpicc.mpich >/dev/null 2>&1 || true
  update-alternatives --set mpirun /usr/bin/mpirun.mpich >/dev/null 2>&1 || true
fi

cargo build --release --locked
cargo install --path . --locked --force --quiet --root "${CARGO_HOME:-$HOME/.cargo}"
echo "setup: dropmpi installed to ${CARGO_HOME:-$HOME/.cargo}/bin ($(command -v dropmpi || echo 'add it to PATH'))"
