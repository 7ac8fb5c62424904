#!/usr/bin/env bash
# Validation against Bai et al. 2015 and physics.md §11. Each case runs its
# scenes with `mpirun -n 2`, analyses them with scripts/validate/<case>.py
# (numpy, h5py, matplotlib in .venv), which writes out/validate/<case>/results.json
# and figures under docs/figures/validation/; then docs/validation.md is
# rebuilt from every results.json present.
#
#   scripts/validate.sh                 every case (about 35 minutes on 2 cores)
#   scripts/validate.sh laplace impact  some cases
#   REUSE=1 scripts/validate.sh ...     analyse existing runs again
#
# Cases: formation laplace oscillation coalescence impact sweeps
# (oscillation and coalescence use the gamma that laplace measures)
set -euo pipefail
cd "$(dirname "$0")/.."
export HDF5_DIR="${HDF5_DIR:-/usr/lib/x86_64-linux-gnu/hdf5/mpich}"
command -v mpirun >/dev/null || scripts/setup.sh
cargo build --release --locked --quiet
bin="$PWD/target/release/dropmpi"
if [ ! -x .venv/bin/python ] || ! .venv/bin/python -c "import numpy, h5py, matplotlib" 2>/dev/null; then
  python3 -m venv .venv && .venv/bin/pip install --quiet numpy h5py matplotlib
fi
py=.venv/bin/python
reuse="${REUSE:-0}"
ranks="${RANKS:-2}"
root=out/validate
mkdir -p "$root" docs/figures/validation

# run NAME SCENE [--set k=v]...: one run into $root/NAME unless reused.
run() {
  local name=$1 scene=$2; shift 2
  local out="$root/$name"
  if [ "$reuse" = 1 ] && [ -f "$out/diagnostics.csv" ]; then return 0; fi
  rm -rf "$out"
  echo "validate: $name" >&2
  if ! RUST_LOG=info mpirun -n "$ranks" "$bin" "$scene" --output "$out" "$@" > "$out.log" 2>&1; then
    # A run that stops (exit 3) is a result too; the analysis reads its log.
    grep -q '^error:' "$out.log" || { cat "$out.log" >&2; exit 1; }
  fi
}

case_formation() {
  run formation input/formation.toml
  $py scripts/validate/formation.py "$root"
}

case_laplace() {
  for h in 2.5 3.0; do
    for t in 0.3 0.4 0.5; do
      for d in 18.05 25.5 36.1 51.1; do
        run "laplace/h$h-T$t-d$d" input/validate/laplace.toml \
          --set material.h=$h --set material.temperature=$t --set drop.0.diameter=$d
      done
    done
  done
  $py scripts/validate/laplace.py "$root"
}

case_oscillation() {
  run oscillation/run input/validate/oscillation.toml
  $py scripts/validate/oscillation.py "$root"
}

case_coalescence() {
  # Snapshots every time unit, for the elongation at t = 56.
  run coalescence/beta input/coalescence.toml --set output.snapshot_every=100
  for eta in 0.0 0.03 0.1; do
    run "coalescence/eta$eta" input/coalescence.toml --set output.snapshot_every=100 --set "viscosity.shear=$eta"
  done
  $py scripts/validate/coalescence.py "$root"
}

case_impact() {
  for d in 19.8 39.6 79.2; do
    run "impact/d$d" input/impact.toml --set drop.0.diameter=$d
  done
  $py scripts/validate/impact.py "$root"
}

# Paper Fig. 15 and 16 at D 79.2 (0.8 m/s and 1x water are impact/d79.2).
case_sweeps() {
  [ -f "$root/impact/d79.2/diagnostics.csv" ] || run impact/d79.2 input/impact.toml --set drop.0.diameter=79.2
  for u in 0.3 0.65; do
    run "sweeps/speed$u" input/impact.toml --set "units.speed=\"$u m/s\""
  done
  for nu in 3 10; do
    run "sweeps/nu$nu" input/impact.toml --set "units.kinematic_viscosity=\"$nu cSt\""
  done
  $py scripts/validate/sweeps.py "$root"
}

cases=("$@")
[ ${#cases[@]} -eq 0 ] && cases=(formation laplace oscillation coalescence impact sweeps)
for c in "${cases[@]}"; do
  declare -F "case_$c" >/dev/null || { echo "validate: unknown case '$c' (formation laplace oscillation coalescence impact sweeps)" >&2; exit 2; }
  mkdir -p "$root/$c"
  "case_$c"
done
$py scripts/validate/report.py "$root" docs/validation.md
