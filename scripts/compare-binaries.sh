#!/usr/bin/env bash
# Bitwise check of a change that must not change results: run the shipped
# scenes, the bench scenes and a few hard cases with two dropmpi binaries
# and compare every output file (snapshots and checkpoints with h5diff,
# which ignores the time stamps HDF5 writes into object headers; every other
# file byte for byte; the error line of a refused or stopped run).
#
#   scripts/compare-binaries.sh OLD_BIN NEW_BIN [OUT_ROOT]
#   RANKS_OLD=1 RANKS_NEW=2 ...      rank counts (default 1 and 2: the new
#                                    binary's runs also check rank independence)
#   THREADS_NEW=3 ...                threads per rank of the new binary's runs
#                                    (default 1: the option is left out)
#   CASES="formation impact" ...     a subset (names below)
#   REUSE=1 ...                      keep finished runs (resumable)
#
# Exit 0 when every case is identical. Takes about 40 minutes on 2 cores
# (the full 2D impact is most of it); `CASES` without impact, a few minutes.
set -uo pipefail
cd "$(dirname "$0")/.."
old=$(realpath "$1"); new=$(realpath "$2"); root=$(realpath -m "${3:-out/compare}")
ranks_old=${RANKS_OLD:-1}; ranks_new=${RANKS_NEW:-2}
# The launcher: DROPMPI_MPIRUN (program and flags; scripts/mpi-env.sh sets it), default mpirun.
read -ra mpirun <<< "${DROPMPI_MPIRUN:-mpirun}"
all_cases=(
  "formation input/formation.toml"
  "coalescence input/coalescence.toml"
  "impact-paper input/impact-paper.toml"
  "impact-paper-warn input/impact-paper.toml --set wall.barrier_check=warn"
  "impact input/impact.toml"
  "impact3d input/impact3d.toml --set run.steps=400 --set output.snapshot_every=100"
  "bench2d-10k input/bench/drop2d.toml --set run.steps=200 --set drop.0.diameter=90.3"
  "bench3d-50k input/bench/drop3d.toml --set run.steps=20 --set drop.0.diameter=37.9"
  "bench2d-skin0 input/bench/drop2d.toml --set run.steps=100 --set drop.0.diameter=90.3 --set decomposition.skin=0.0"
  "inviscid-energy input/stress/inviscid-energy.toml --set run.steps=4000"
  "eight-drops input/stress/eight-drops.toml --set run.steps=4000"
  "hot input/stress/hot.toml"
  "wall-edge input/stress/wall-edge.toml"
  "laplace input/validate/laplace.toml"
  "oscillation input/validate/oscillation.toml"
  "ckpt input/formation.toml --set checkpoint.every_steps=2500 --set run.steps=6000"
  "restart input/formation.toml --set checkpoint.every_steps=2500 --set run.steps=8000 --restart ROOT/ckpt/checkpoint.h5"
)

run_all() { # BIN DIR RANKS [THREADS]
  local bin=$1 dir=$2 ranks=$3 threads=${4:-1} c name scene rest start
  local thread_args=()
  # Only when asked: a binary from before --threads existed refuses it.
  [[ "$threads" != 1 ]] && thread_args=(--threads "$threads")
  mkdir -p "$dir"
  for c in "${all_cases[@]}"; do
    read -r name scene rest <<< "$c"
    [[ -n "${CASES:-}" && " $CASES " != *" $name "* ]] && continue
    [[ "${REUSE:-0}" == 1 && -f "$dir/$name.done" ]] && continue
    rest=${rest//ROOT/$dir}
    rm -rf "${dir:?}/$name"
    start=$(date +%s)
    # shellcheck disable=SC2086
    RUST_LOG=info "${mpirun[@]}" -n "$ranks" "$bin" $scene $rest "${thread_args[@]}" --output "$dir/$name" > "$dir/$name.log" 2>&1
    echo "$name: exit $?, $(( $(date +%s) - start )) s ($ranks rank(s) x $threads thread(s), $bin)"
    touch "$dir/$name.done"
  done
}

same_case() { # NAME: 0 when identical
  local c=$1 a="$root/old/$1" b="$root/new/$1" f n=0 fails=0
  local ea eb
  ea=$(grep -h "^error" "$root/old/$c.log"); eb=$(grep -h "^error" "$root/new/$c.log")
  [[ "$ea" == "$eb" ]] || { echo "$c: the error lines differ"; return 1; }
  if [[ ! -d "$a" && ! -d "$b" ]]; then
    echo "$c: no output from either, the same error line"
    return 0
  fi
  local la lb
  la=$(cd "$a" && find . -type f ! -name provenance.toml | sort)
  lb=$(cd "$b" && find . -type f ! -name provenance.toml | sort)
  [[ "$la" == "$lb" ]] || { echo "$c: the lists of files differ"; return 1; }
  for f in $la; do
    n=$((n + 1))
    if [[ $f == *.h5 ]]; then
      h5diff -q "$a/$f" "$b/$f" > /dev/null 2>&1 || { echo "$c/$f: h5diff finds differences"; fails=$((fails + 1)); }
    elif [[ $f == ./scene.toml ]]; then
      # It records the output directory, which differs, and the threads (THREADS_NEW).
      cmp -s <(sed "s#$a##g; /^threads = /d" "$a/$f") <(sed "s#$b##g; /^threads = /d" "$b/$f") ||
        { echo "$c/$f differs"; fails=$((fails + 1)); }
    else
      cmp -s "$a/$f" "$b/$f" || { echo "$c/$f differs"; fails=$((fails + 1)); }
    fi
  done
  echo "$c: $n files, $fails differ"
  [[ $fails == 0 ]]
}

run_all "$old" "$root/old" "$ranks_old"
run_all "$new" "$root/new" "$ranks_new" "${THREADS_NEW:-1}"
bad=0
for c in "${all_cases[@]}"; do
  name=${c%% *}
  [[ -n "${CASES:-}" && " $CASES " != *" $name "* ]] && continue
  same_case "$name" || bad=1
done
exit $bad
