#!/usr/bin/env bash
# Ranks x threads for a scene on CORES cores, from `dropmpi check SCENE
# --cores CORES` (no MPI needed: it runs on a login node). Prints "RANKS THREADS".
#
#   scripts/cluster/layout.sh input/impact3d.toml 32        -> e.g. "6 5"
#   scripts/cluster/layout.sh SCENE CORES --set key=value    (overrides as for a run)
set -euo pipefail
scene=${1:?usage: layout.sh SCENE CORES [--set key=value]...}
cores=${2:?usage: layout.sh SCENE CORES [--set key=value]...}
shift 2
bin=${DROPMPI:-dropmpi}
line=$("$bin" check "$scene" --cores "$cores" "$@" 2>/dev/null | grep '^layout for') || {
  echo "layout.sh: '$bin check $scene --cores $cores' failed; run it by hand to see why" >&2
  exit 2
}
# "layout for C cores: R ranks x T threads (...)"
read -r ranks threads < <(sed -E 's/^layout for [0-9]+ cores: ([0-9]+) ranks x ([0-9]+) threads.*/\1 \2/' <<< "$line")
echo "$ranks $threads"
