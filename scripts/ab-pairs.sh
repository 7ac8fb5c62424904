#!/usr/bin/env bash
# Paired A/B timing (a benchmark, not a test): the step loop's wall-clock of
# two configurations, run alternately in ABBA order so that a slow minute of
# the shared machine falls on both. Prints one line per pair: A's and B's
# seconds and 100 (A / B - 1), so a positive number means B was faster.
#
#   scripts/ab-pairs.sh N "RANKS BINARY THREADS" "RANKS BINARY THREADS" [--set key=value]...
#   SCENE=input/bench/drop2d.toml scripts/ab-pairs.sh ...   (default: the 3D bench drop)
#   AT_ONCE=1 scripts/ab-pairs.sh ...   A and B at the same time, each pinned to one core
#                                      (taskset; the cores swap every pair; 1-rank configurations
#                                      only): a slow minute then falls on both of a pair alike.
#
# Example, the attempts in docs/performance.md (20 steps of the 3D ball, 1 x 1,
# a build of the commit before against the working tree's):
#   scripts/ab-pairs.sh 4 "1 /path/to/old/dropmpi 1" "1 target/release/dropmpi 1" \
#     --set run.steps=20 --set drop.0.diameter=37.9
set -uo pipefail
# No cd: binaries and SCENE are taken relative to where the script is called.
root=$(cd "$(dirname "$0")/.." && pwd)
if (( $# < 3 )) || ! [[ "$1" =~ ^[1-9][0-9]*$ ]]; then
  sed -n '2,13p' "$0" >&2
  exit 2
fi
n=$1; a=$2; b=$3; shift 3
read -ra mpirun <<< "${DROPMPI_MPIRUN:-mpirun}"
scene=${SCENE:-$root/input/bench/drop3d.toml}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
run() { # TAG "RANKS BINARY THREADS" [--set ...] -> seconds of the step loop
  local tag=$1 config=$2 ranks bin threads
  shift 2
  read -r ranks bin threads <<< "$config"
  # Only when asked: a binary from before --threads existed refuses it.
  local thread_args=()
  [[ "$threads" != 1 ]] && thread_args=(--threads "$threads")
  local launch=("${mpirun[@]}" -n "$ranks")
  # At once: one process per core, without mpirun (a 1-rank run needs none).
  [[ -n "${AT_ONCE:-}" ]] && launch=(taskset -c "$CORE")
  if ! RUST_LOG=info "${launch[@]}" "$bin" "$scene" "$@" "${thread_args[@]}" --output "$out/run-$tag" > "$out/log-$tag" 2>&1; then
    echo "ab-pairs: $config failed; its log:" >&2
    cat "$out/log-$tag" >&2
    exit 1
  fi
  grep -o 'done: .* in [0-9.]* s' "$out/log-$tag" | grep -o '[0-9.]* s$' | tr -d ' s'
}
for ((k = 1; k <= n; k++)); do
  if [[ -n "${AT_ONCE:-}" ]]; then
    (CORE=$((k % 2)) run a "$a" "$@" > "$out/time-a") &
    tb=$(CORE=$(((k + 1) % 2)) run b "$b" "$@") || exit 1
    wait $! || exit 1
    ta=$(cat "$out/time-a")
  elif (( k % 2 )); then ta=$(run a "$a" "$@") || exit 1; tb=$(run b "$b" "$@") || exit 1
  else tb=$(run b "$b" "$@") || exit 1; ta=$(run a "$a" "$@") || exit 1; fi
  echo "$k $ta $tb $(awk -v x="$ta" -v y="$tb" 'BEGIN { printf "%+.1f", 100 * (x / y - 1) }')"
done
