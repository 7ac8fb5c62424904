#!/usr/bin/env bash
# Ranks x threads for a scene on CORES cores, and the grid of the ranks, from
# `dropmpi check SCENE --cores CORES` (no MPI needed: it runs on a login
# node). Prints "RANKS THREADS SLABS_PER_COLUMN"; the last is the value of
# decomposition.slabs_per_column (1: plain slabs) the run should be given.
#
#   scripts/cluster/layout.sh input/impact3d.toml 32        -> e.g. "32 1 8"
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
# "layout for C cores: R ranks x T threads, as ... (decomposition.slabs_per_column = K; ...)"
read -r ranks threads per_column < <(sed -E 's/^layout for [0-9]+ cores: ([0-9]+) ranks x ([0-9]+) threads, .*\(decomposition\.slabs_per_column = ([0-9]+);.*/\1 \2 \3/' <<< "$line")
if ! [[ "$ranks" =~ ^[0-9]+$ && "$threads" =~ ^[0-9]+$ && "${per_column:-}" =~ ^[0-9]+$ ]]; then
  echo "layout.sh: cannot read ranks, threads and slabs per column from: $line" >&2
  exit 2
fi
echo "$ranks $threads $per_column"
