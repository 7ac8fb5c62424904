# Sourced (in bash), not run: choose the MPI (and its parallel HDF5) that a build, the
# tests and the scripts of this shell use, on Debian 12:
#
#   . scripts/mpi-env.sh openmpi    Open MPI 4.1 + /usr/lib/x86_64-linux-gnu/hdf5/openmpi
#   . scripts/mpi-env.sh mpich      MPICH 4.0 + /usr/lib/x86_64-linux-gnu/hdf5/mpich (the default stack)
#
# It exports
#   DROPMPI_MPI       the name (openmpi or mpich)
#   MPICC             the compiler wrapper rsmpi's build asks for flags (mpicc.openmpi, mpicc.mpich)
#   HDF5_DIR          the parallel HDF5 of that MPI (the hdf5 crate's build reads it)
#   CARGO_TARGET_DIR  one build directory per MPI: rsmpi's build script does not rerun when
#                     MPICC changes, so two MPIs must never share one (mpich: target/, the
#                     default; openmpi: target/openmpi/; DROPMPI_TARGET_DIR_MPICH and
#                     DROPMPI_TARGET_DIR_OPENMPI choose others)
#   DROPMPI_MPIRUN    the launcher the tests and scripts start jobs with (program and flags:
#                     mpirun.mpich; mpirun.openmpi --oversubscribe --quiet)
#   PATH              first CARGO_TARGET_DIR/release (that build's dropmpi) and a directory
#                     where mpirun, mpiexec and mpicc are that MPI's
# and for Open MPI as root OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 (Open
# MPI's mpirun refuses root without them). Sourcing it again with the other name switches
# back. It installs nothing: `scripts/setup.sh --openmpi` installs the Open MPI packages.
# docs/cluster.md ("Open MPI") says what differs between the two.

_dropmpi_mpi_env() {
  local name="${1:-}" repo
  repo="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
  local mpirun mpicc hdf5 target
  case "$name" in
    openmpi)
      mpirun=mpirun.openmpi
      mpicc=mpicc.openmpi
      hdf5=/usr/lib/x86_64-linux-gnu/hdf5/openmpi
      target="${DROPMPI_TARGET_DIR_OPENMPI:-$repo/target/openmpi}"
      ;;
    mpich)
      mpirun=mpirun.mpich
      mpicc=mpicc.mpich
      hdf5=/usr/lib/x86_64-linux-gnu/hdf5/mpich
      target="${DROPMPI_TARGET_DIR_MPICH:-$repo/target}"
      ;;
    '')
      echo "mpi-env: name the MPI: '. scripts/mpi-env.sh openmpi' or '. scripts/mpi-env.sh mpich'" >&2
      return 2
      ;;
    *)
      echo "mpi-env: unknown MPI '$name': use '. scripts/mpi-env.sh openmpi' or '. scripts/mpi-env.sh mpich'" >&2
      return 2
      ;;
  esac
  if ! command -v "$mpirun" >/dev/null 2>&1 || ! command -v "$mpicc" >/dev/null 2>&1 || [ ! -d "$hdf5" ]; then
    local how="scripts/setup.sh"
    [ "$name" = openmpi ] && how="scripts/setup.sh --openmpi"
    echo "mpi-env: $name is not installed ($mpirun, $mpicc, $hdf5): run $how" >&2
    return 1
  fi

  # Take out what an earlier call put on PATH, then put this MPI's first.
  local bindir="$target/mpi-bin"
  if [ -n "${_DROPMPI_MPI_PATH:-}" ]; then
    PATH=":$PATH:"
    PATH="${PATH//:"${_DROPMPI_MPI_PATH}":/:}"
    PATH="${PATH#:}"
    PATH="${PATH%:}"
  fi
  mkdir -p "$bindir"
  ln -sf "$(command -v "$mpirun")" "$bindir/mpirun"
  ln -sf "$(command -v "$mpirun")" "$bindir/mpiexec"
  ln -sf "$(command -v "$mpicc")" "$bindir/mpicc"
  export _DROPMPI_MPI_PATH="$target/release:$bindir"
  export PATH="$_DROPMPI_MPI_PATH:$PATH"

  export DROPMPI_MPI="$name"
  export MPICC="$mpicc"
  export HDF5_DIR="$hdf5"
  export CARGO_TARGET_DIR="$target"
  if [ "$name" = openmpi ]; then
    # More ranks than cores (the tests run up to 4 on 2 cores) needs --oversubscribe;
    # --quiet keeps mpirun's own notes off stderr ("N process(es) returned a non-zero
    # exit code ..." after every exit 2, 3 or 4), where the tests expect dropmpi's lines
    # only. It also hides mpirun's own errors: drop it to see why a launch fails.
    export DROPMPI_MPIRUN="$mpirun --oversubscribe --quiet"
    if [ "$(id -u)" -eq 0 ]; then
      export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
    fi
  else
    export DROPMPI_MPIRUN="$mpirun"
    unset OMPI_ALLOW_RUN_AS_ROOT OMPI_ALLOW_RUN_AS_ROOT_CONFIRM
  fi

  local mpi_version hdf5_version parallel
  if [ "$name" = openmpi ]; then
    mpi_version="$(ompi_info --version 2>/dev/null | head -n1)"
  else
    mpi_version="MPICH $(mpichversion 2>/dev/null | awk '/MPICH Version/ {print $3}')"
  fi
  hdf5_version="$(awk -F': *' '/HDF5 Version/ {print $2; exit}' "$hdf5/lib/libhdf5.settings" 2>/dev/null)"
  parallel="$(awk -F': *' '/Parallel HDF5/ {print $2; exit}' "$hdf5/lib/libhdf5.settings" 2>/dev/null)"
  echo "mpi-env: $name: $mpi_version; HDF5 ${hdf5_version:-?} (parallel: ${parallel:-?}) at $hdf5;" \
    "build in $target; launcher '$DROPMPI_MPIRUN'" >&2
}

if [ "${BASH_SOURCE[0]:-}" = "$0" ]; then
  echo "mpi-env: source it, it cannot change the shell that runs it: . scripts/mpi-env.sh ${1:-openmpi|mpich}" >&2
  unset -f _dropmpi_mpi_env
  exit 2
fi
# $? is expanded before the function is unset.
_dropmpi_mpi_env "$@"
eval "unset -f _dropmpi_mpi_env; return $?"
