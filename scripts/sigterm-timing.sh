#!/usr/bin/env bash
# How long a run takes from SIGTERM to its checkpoint on disk (not a test):
# the run starts under this shell's launcher, and once it has written more
# than WARM_ROWS (default 3) lines of diagnostics.csv every rank gets SIGTERM
# at once, the way Slurm's --signal delivers it (TO=launcher: the launcher
# gets it instead, as from PBS or timeout(1)). Printed per run: the
# checkpoint's step and size, the seconds from the signal to the last write
# of checkpoint.h5 and of run-status (their modification times: the launcher
# may hold the ranks' log lines back) and to the launcher's exit, and
# run-status. Under Open
# MPI compare the first figure with the grace that mpirun gives after it
# passes SIGTERM on (odls_base_sigkill_timeout, 1 s by default;
# docs/cluster.md, "Open MPI").
#
#   scripts/sigterm-timing.sh                       the SIGTERM test's scene (tests/io/restart.rs)
#   scripts/sigterm-timing.sh SCENE RANKS [ARGS...] another scene (ARGS: --set K=V ...)
#   REPEATS=3 scripts/sigterm-timing.sh ...         several runs, one line each
#   TO=launcher scripts/sigterm-timing.sh ...       signal the launcher, not the ranks
#
# The launcher is DROPMPI_MPIRUN (`. scripts/mpi-env.sh openmpi` first for Open MPI).
set -euo pipefail
cd "$(dirname "$0")/.."
export HDF5_DIR="${HDF5_DIR:-/usr/lib/x86_64-linux-gnu/hdf5/mpich}"
read -ra mpirun <<< "${DROPMPI_MPIRUN:-mpirun}"
cargo build --release --locked --quiet
bin="$(realpath "${CARGO_TARGET_DIR:-target}/release/dropmpi")"
if [ $# -eq 0 ]; then
  set -- input/coalescence.toml 2 --set relax.steps=100 --set output.snapshot_every=200 \
    --set decomposition.rebalance_every=50 --set run.steps=1500
fi
scene=$1 ranks=$2
shift 2
warm=${WARM_ROWS:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The dropmpi processes writing to $1 (their command lines name it).
rank_pids() {
  local p args
  for p in /proc/[0-9]*; do
    args=$( { tr '\0' '\n' < "$p/cmdline"; } 2>/dev/null) || continue
    [ "$(head -n1 <<< "$args")" = "$bin" ] && grep -qxF -- "$1" <<< "$args" && echo "${p#/proc/}"
  done
}
rows() { [ -f "$1" ] && wc -l < "$1" || echo 0; }

to=${TO:-ranks}
case $to in ranks | launcher) ;; *) echo "sigterm-timing: TO=ranks or TO=launcher, not '$to'" >&2; exit 2 ;; esac
echo "sigterm-timing: $scene on $ranks rank(s), launcher '${mpirun[*]}', SIGTERM to the $to"
for k in $(seq "${REPEATS:-1}"); do
  out="$work/run$k"
  RUST_LOG=info "${mpirun[@]}" -n "$ranks" "$bin" "$scene" "$@" --output "$out" > /dev/null 2> "$out.log" &
  launcher=$!
  while [ "$(rows "$out/diagnostics.csv")" -le "$warm" ]; do sleep 0.05; done
  read -ra pids <<< "$(rank_pids "$out" | tr '\n' ' ')"
  [ "${#pids[@]}" -eq "$ranks" ] || { echo "sigterm-timing: found ranks '${pids[*]}', expected $ranks" >&2; exit 1; }
  sent=$EPOCHREALTIME
  if [ "$to" = launcher ]; then
    kill -TERM "$launcher"
  else
    kill -TERM "${pids[@]}"
  fi
  code=0
  wait "$launcher" || code=$?
  ended=$EPOCHREALTIME
  # Seconds from the signal to a file's last write ("none": not written).
  after() { stat -c %.9Y "$1" 2>/dev/null | awk -v s="$sent" '{ printf "%.2f s", $1 - s }' | grep . || echo none; }
  step=$(sed -n 's/.*checkpoint at step \([0-9]*\) .*/\1/p' "$out.log" | head -n1)
  size=$(stat -c %s "$out/checkpoint.h5" 2>/dev/null || echo 0)
  echo "run $k: checkpoint at step ${step:-none} ($(awk -v b="$size" 'BEGIN { printf "%.1f", b / 1e6 }') MB)" \
    "written $(after "$out/checkpoint.h5") after SIGTERM; run-status $(after "$out/run-status");" \
    "launcher exited $(awk -v a="$sent" -v b="$ended" 'BEGIN { printf "%.2f", b - a }') s with $code;" \
    "run-status: $(cat "$out/run-status" 2>/dev/null || echo none)"
done
