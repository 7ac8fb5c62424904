#!/usr/bin/env bash
# SIGTERM and restart on the 3D impact (issue 5, "done when"): the scene run
# straight through, and the same run stopped with SIGTERM half-way, then
# restarted from its checkpoint (on RESTART_RANKS ranks), must end with the
# same bits: every snapshot from the checkpoint on passes h5diff and
# diagnostics.csv is byte for byte the same.
#
#   scripts/restart-check.sh            to t = 20 (about 3 minutes on 2 cores)
#   END=200 scripts/restart-check.sh    the whole scene (about 40 minutes)
#
# The launcher is DROPMPI_MPIRUN (default mpirun; `. scripts/mpi-env.sh
# openmpi` for Open MPI). The signal goes to the launcher, as PBS's or a
# `timeout` does. Open MPI's mpirun passes SIGTERM on only after
# odls_base_sigkill_timeout seconds and sends SIGKILL as many seconds later
# (1 s by default), and exits 1 itself: for it the stopped run gets
# `--mca odls_base_sigkill_timeout ${OMPI_SIGKILL_TIMEOUT:-60}`, and the
# run-status file, not the exit code, must say 4 (docs/cluster.md, "Open MPI").
set -euo pipefail
cd "$(dirname "$0")/.."
export HDF5_DIR="${HDF5_DIR:-/usr/lib/x86_64-linux-gnu/hdf5/mpich}"
read -ra mpirun <<< "${DROPMPI_MPIRUN:-mpirun}"
cargo build --release --locked --quiet
bin="${CARGO_TARGET_DIR:-$PWD/target}/release/dropmpi"
open_mpi=0
"${mpirun[0]}" --version 2>&1 | grep -q -e "Open MPI" -e OpenRTE && open_mpi=1
stop_flags=()
[ "$open_mpi" = 1 ] && stop_flags=(--mca odls_base_sigkill_timeout "${OMPI_SIGKILL_TIMEOUT:-60}")
end=${END:-20}
ranks=${RANKS:-2}
restart_ranks=${RESTART_RANKS:-1}
root=out/restart-check
rm -rf "$root"
mkdir -p "$root"
sets=(--set "run.end_time=$end" --set output.snapshot_every=50)

started=$(date +%s)
"${mpirun[@]}" -n "$ranks" "$bin" input/impact3d.toml "${sets[@]}" --output "$root/straight" 2> "$root/straight.log"
straight_seconds=$(( $(date +%s) - started ))
echo "straight run: $straight_seconds s"

"${mpirun[@]}" ${stop_flags[@]+"${stop_flags[@]}"} -n "$ranks" "$bin" input/impact3d.toml "${sets[@]}" \
  --output "$root/stopped" 2> "$root/stopped.log" &
pid=$!
sleep $(( straight_seconds / 2 > 1 ? straight_seconds / 2 : 1 ))
sent=$(date +%s.%N)
kill -TERM $pid
code=0
wait $pid || code=$?
echo "SIGTERM to the launcher's exit: $(awk -v a="$sent" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }') s"
if [ "$open_mpi" = 1 ]; then
  grep -q '^4 stopped on SIGTERM' "$root/stopped/run-status" 2>/dev/null || {
    echo "restart-check: run-status does not say 4 (mpirun exit $code): $(cat "$root/stopped/run-status" 2>/dev/null)" >&2
    tail -3 "$root/stopped.log" >&2
    exit 1
  }
else
  [ "$code" = 4 ] || { echo "restart-check: the stopped run exited with $code, expected 4" >&2; tail -3 "$root/stopped.log" >&2; exit 1; }
fi
grep '^error: stopped on SIGTERM' "$root/stopped.log"
step=$(h5dump -a /step "$root/stopped/checkpoint.h5" | awk '/\(0\)/ {print $2}')
echo "checkpoint at step $step; restarting on $restart_ranks rank(s)"
"${mpirun[@]}" -n "$restart_ranks" "$bin" input/impact3d.toml "${sets[@]}" --output "$root/stopped" \
  --restart "$root/stopped/checkpoint.h5" 2> "$root/restart.log"

cmp "$root/straight/diagnostics.csv" "$root/stopped/diagnostics.csv"
compared=0
for f in "$root"/straight/snapshots/snap_*.h5; do
  name=$(basename "$f")
  s=$((10#$(echo "$name" | tr -dc 0-9)))
  [ "$s" -ge "$step" ] || continue
  h5diff "$f" "$root/stopped/snapshots/$name" > /dev/null
  compared=$((compared + 1))
done
echo "restart-check: identical: diagnostics.csv and $compared snapshots from step $step to the end (t = $end)"
