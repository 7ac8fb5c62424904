#!/usr/bin/env bash
# The scaling model of issue 16 (docs/scaling.md), from the real code:
#
#   1. the 3D impact (input/impact3d.toml) on 2 ranks, stopped soon after
#      its maximum spread (the spread fell 5 % below its maximum, the recoil
#      `dropmpi analyse` calls a maximum); the snapshot at the maximum;
#   2. the costs on this machine: short runs restarted from the impact's
#      checkpoint on 1 rank x 1 thread, 1 x 2 and 2 x 1 (per-entry, per-
#      particle and threading costs; the 2-rank run checks the model), and
#      the solver's exchange timed between two ranks (dropmpi-scaling ping);
#   3. the model (dropmpi-scaling model: the snapshot scaled up to about 1M,
#      10M and 100M particles, split by the solver's slab code and by a slab
#      grid on two axes, P = 16..1024 ranks x T = 1..16 threads);
#   4. docs/scaling.md and docs/figures/scaling-efficiency.png; the costs also go to
#      src/scaling/measured_costs.json, which `dropmpi check --cores` predicts with.
#
#   scripts/scaling.sh           everything (about 20-40 minutes on 2 cores)
#   REUSE=1 scripts/scaling.sh   reuse the impact run and the cost runs (their logs)
#                                (a stopped impact run resumes from its checkpoint)
#   REPEATS=5 scripts/scaling.sh more repeats of the cost runs (default 3)
set -euo pipefail
cd "$(dirname "$0")/.."
started=$(date +%s)
export HDF5_DIR="${HDF5_DIR:-/usr/lib/x86_64-linux-gnu/hdf5/mpich}"
command -v mpirun >/dev/null || scripts/setup.sh
cargo build --release --locked --quiet --bins
target="${CARGO_TARGET_DIR:-target}"
bin="$target/release/dropmpi"
model="$target/release/dropmpi-scaling"
if [ ! -x .venv/bin/python ] || ! .venv/bin/python -c "import numpy, h5py, matplotlib" 2>/dev/null; then
  python3 -m venv .venv && .venv/bin/pip install --quiet numpy h5py matplotlib
fi
py=.venv/bin/python
reuse="${REUSE:-0}"
repeats="${REPEATS:-3}"
root=out/scaling
run=$root/impact3d
scene=input/impact3d.toml
mkdir -p "$root"

# ---- 1. the impact to its maximum spread ----
# End time 150 is a bound, never reached: the watcher stops the run with
# SIGTERM (a checkpoint, exit 4) once the spread has recoiled. A snapshot
# every 40 steps (about 1.5 time units at the maximum) and a checkpoint
# every 40 steps, each kept (checkpoints/), so that the cost runs can start
# from the state at the maximum; the checkpoints also flush diagnostics.csv,
# which the watcher reads.
run_sets=(--set run.end_time=150 --set output.snapshot_every=40 --set output.diagnostics_every=20
  --set checkpoint.every_steps=40)
if [[ "$reuse" == 1 && -f "$root/run.json" ]]; then
  echo "scaling: reusing the impact run ($root/run.json)" >&2
else
  restart=()
  previous=0
  if [[ "$reuse" == 1 && -f "$run/checkpoint.h5" ]]; then
    restart=(--restart "$run/checkpoint.h5")
    previous=$(cat "$root/run-seconds" 2>/dev/null || echo 0)
    echo "scaling: resuming the impact run from $run/checkpoint.h5" >&2
  else
    rm -rf "$run" "$root/impact3d.log"
  fi
  mkdir -p "$run/checkpoints"
  echo "scaling: the impact on 2 ranks until its spread recoils (log: $root/impact3d.log)" >&2
  run_started=$(date +%s)
  mpirun -n 2 "$bin" "$scene" "${run_sets[@]}" --output "$run" "${restart[@]}" >> "$root/impact3d.log" 2>&1 &
  pid=$!
  polls=0
  while kill -0 "$pid" 2>/dev/null; do
    sleep 5
    echo "$(( previous + $(date +%s) - run_started ))" > "$root/run-seconds"
    $py scripts/scaling.py keep-checkpoint "$run"
    polls=$((polls + 1))
    if (( polls % 3 == 0 )) && [[ -f "$run/diagnostics.csv" ]] && $py scripts/scaling.py watch "$run/diagnostics.csv"; then
      kill -TERM "$pid" 2>/dev/null || true
      break
    fi
  done
  code=0
  wait "$pid" || code=$?
  echo "$(( previous + $(date +%s) - run_started ))" > "$root/run-seconds"
  # 4: stopped on SIGTERM with a checkpoint (the normal end here); 0: the
  # end time came first. Anything else: the run failed.
  if [[ "$code" != 0 && "$code" != 4 ]]; then
    echo "scaling: the impact run exited with $code; its log: $root/impact3d.log" >&2
    tail -5 "$root/impact3d.log" >&2
    exit 1
  fi
  "$bin" analyse "$run" --json > "$root/analysis.json"
  # run.json names the snapshot at the maximum and copies the checkpoint
  # nearest it to $root/max-checkpoint.h5 (the others are deleted).
  $py scripts/scaling.py locate "$root/analysis.json" "$run" "$(cat "$root/run-seconds")" "$root/max-checkpoint.h5" \
    > "$root/run.json"
  rm -rf "$root/costs.json" "$root/cost"
fi
snapshot=$($py -c "import json, sys; print(json.load(open(sys.argv[1]))['snapshot'])" "$root/run.json")
echo "scaling: the maximum spread is $snapshot" >&2

# ---- 2. the costs ----
# Each cost run waits (up to 5 minutes) for the machine to be mostly idle
# (scaling.py quiet): other work on the 2 shared cores only slows a run, so
# the costs are taken from the fastest repeat.
if [[ "$reuse" == 1 && -f "$root/cost/seconds" ]]; then
  echo "scaling: reusing the cost runs ($root/cost)" >&2
  $py scripts/scaling.py costs "$root/cost" "$(cat "$root/cost/seconds")" > "$root/costs.json"
else
  costs_started=$(date +%s)
  rm -rf "$root/cost"
  mkdir -p "$root/cost"
  # About 60 steps (the first rebuilds the lists, as every restart): the
  # scene ends by time (run.steps and run.end_time exclude each other), so
  # 60 steps of the checkpoint's dt.
  end=$($py scripts/scaling.py cost-end "$root/max-checkpoint.h5" 60)
  # No snapshots or diagnostics rows before the end: the loop is all steps.
  cost_sets=(--set "run.end_time=$end" --set output.snapshot_every=100000
    --set output.diagnostics_every=100000 --set checkpoint.every_steps=0)
  # Repeats outside, configurations inside: a noisy minute of the shared
  # machine falls on all of them (as scripts/bench.sh).
  for ((k = 1; k <= repeats; k++)); do
    for config in 1x1 1x2 2x1; do
      ranks=${config%x*}
      threads=${config#*x}
      dir="$root/cost/$config-$k"
      mkdir -p "$dir"
      cp "$root/max-checkpoint.h5" "$dir/checkpoint.h5"
      idle=$($py scripts/scaling.py quiet 300)
      echo "scaling: cost run $config ($ranks rank(s) x $threads thread(s)), repeat $k (machine $idle idle)" >&2
      echo "machine idle before the run: $idle" > "$dir.log"
      RUST_LOG=info mpirun -n "$ranks" "$bin" "$scene" "${cost_sets[@]}" --threads "$threads" --output "$dir" \
        --restart "$dir/checkpoint.h5" >> "$dir.log" 2>&1
      # The first 1 x 1 run's last state: the model of the run's own
      # particles, checked against these runs, is fed with it.
      if [[ "$config" == 1x1 && "$k" == 1 ]]; then
        mv "$(ls "$dir"/snapshots/snap_*.h5 | tail -1)" "$root/cost/end.h5"
      fi
      rm -rf "$dir"
    done
    idle=$($py scripts/scaling.py quiet 300)
    echo "scaling: the exchange between 2 ranks, repeat $k (machine $idle idle)" >&2
    mpirun -n 2 "$model" ping > "$root/cost/ping-$k.json"
  done
  echo "$(( $(date +%s) - costs_started ))" > "$root/cost/seconds"
  $py scripts/scaling.py costs "$root/cost" "$(cat "$root/cost/seconds")" > "$root/costs.json"
  # The costs `dropmpi check --cores` predicts with (src/scaling/advice.rs
  # compiles this copy in); only when they were measured, not when reused.
  $py scripts/scaling.py source-costs "$root/costs.json" src/scaling/measured_costs.json
fi

# ---- 3. the model ----
echo "scaling: the model (about 1M, 10M and 100M particles)" >&2
model_started=$(date +%s)
"$model" model "$run" "$snapshot" --costs "$root/costs.json" --factors 3,7,16 \
  --summary "$root/summary.json" > "$root/model.csv"
# The run's own particles on 1 and 2 ranks, exact work: against the cost runs.
"$model" model "$run" "$root/cost/end.h5" --costs "$root/costs.json" --factors 1 --ranks 1,2 --threads 1,2 --exact \
  > "$root/model-run.csv"
"$model" work-check "$run" "$snapshot" --factors 1,2 --ranks 2,16,64 > "$root/work-check.csv"
echo "$(( $(date +%s) - model_started ))" > "$root/model-seconds"

# ---- 4. the document ----
$py scripts/scaling.py report "$root" docs/scaling.md docs/figures/scaling-efficiency.png \
  "$(( $(date +%s) - started ))" "$reuse"
echo "scaling: wrote docs/scaling.md and docs/figures/scaling-efficiency.png in $(( $(date +%s) - started )) s" >&2
