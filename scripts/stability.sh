#!/usr/bin/env bash
# The stress suite in full, and the limits behind it: every scene of
# input/stress/ to its end on 1 and 2 ranks, the impact speed each drop
# resolution survives, the lattice spacing a block survives, and what keeps
# energy-mode splashes warm. Each run is analysed by scripts/stability/analyse.py
# (its checks and budgets from `dropmpi analyse`, docs/analysis.md; numpy in
# .venv); scripts/stability/report.py writes docs/stability.md.
#
#   scripts/stability.sh               everything (about 1.5 hours on 2 cores; the
#                                      D 158.4 impacts are 15-20 minutes each)
#   scripts/stability.sh scenes speed  some parts (scenes speed spinodal hot energy fuzz)
#   REUSE=1 scripts/stability.sh       analyse existing runs again
#
# The short variants with asserted criteria are tests/run/stress.rs (in scripts/test.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/prelude.sh
reuse="${REUSE:-0}"
root=out/stability
mkdir -p "$root"

# run NAME RANKS SCENE [--set k=v]...: one run into $root/NAME, its log, its
# exit code and wall-clock, and the criteria in $root/NAME.json. Returns the
# run's exit code (0 finished, 2 refused, 3 stopped unstable).
run() {
  local name=$1 ranks=$2 scene=$3; shift 3
  local out="$root/$name" code=0 seconds
  mkdir -p "$(dirname "$out")"
  if [ "$reuse" = 1 ] && [ -f "$out.run" ]; then
    read -r code seconds < "$out.run"
  else
    rm -rf "$out"
    echo "stability: $name ($ranks rank(s))" >&2
    local started; started=$(date +%s.%N)
    RUST_LOG=info timeout 3600 "${mpirun[@]}" -n "$ranks" "$bin" "$scene" --output "$out" "$@" > "$out.log" 2>&1 || code=$?
    seconds=$(echo "$(date +%s.%N) $started" | awk '{printf "%.1f", $1 - $2}')
    echo "$code $seconds" > "$out.run"
  fi
  $py scripts/stability/analyse.py "$out" "$code" "$out.log" --ranks "$ranks" --seconds "$seconds" \
    --scene "$scene" --sets "$*" > "$out.json"
  return "$code"
}

part_scenes() {
  for scene in input/stress/*.toml; do
    local name; name=$(basename "$scene" .toml)
    for ranks in 1 2; do
      run "scenes/$name-r$ranks" "$ranks" "$scene" || true
    done
  done
  # A lattice beyond the spinodal is refused before anything runs.
  run "scenes/beyond-spinodal-r1" 1 input/stress/spinodal.toml --set drop.0.spacing=0.83 || true
}

# The highest impact speed (m/s, water 2.8 mm, Weber/Reynolds/Bond matched)
# each drop resolution survives through first contact and spreading: speeds
# in rising order (from a start below each size's limit) until the first that
# stops, then the midpoint.
impact_at() { # NAME D SPEED
  local end; end=$(awk -v v="$3" 'BEGIN { printf "%.3f", 9.0 * 0.8 / v }')
  run "$1" 2 input/stress/impact-2ms.toml --set drop.0.diameter=$2 \
    --set "units.speed=\"$3 m/s\"" --set "units.end=\"$end ms\"" \
    --set "wall.x=[-400.0, 400.0]" --set "domain.min=[-500.0, -20.0]" --set "domain.max=[500.0, 300.0]"
}
part_speed() {
  # SPEED_SIZES="19.8:0.2 39.6:0.2" limits the scan (D:first speed); the page keeps the
  # committed rows of the sizes left out, marked as carried over.
  for start in ${SPEED_SIZES:-19.8:0.2 39.6:0.2 79.2:0.2 158.4:0.8}; do
    local d=${start%%:*} from=${start##*:} last=""
    for v in 0.2 0.4 0.6 0.8 1.0 1.2 1.5 2.0 4.0 8.0; do
      awk -v v="$v" -v f="$from" 'BEGIN { exit !(v >= f) }' || continue
      if impact_at "speed/d$d-v$v" "$d" "$v"; then
        last=$v
      else
        if [ -n "$last" ]; then
          impact_at "speed/d$d-v$(awk -v a="$last" -v b="$v" 'BEGIN { printf "%.2f", 0.5 * (a + b) }')" "$d" \
            "$(awk -v a="$last" -v b="$v" 'BEGIN { printf "%.2f", 0.5 * (a + b) }')" || true
        fi
        break
      fi
    done
  done
}

# The largest lattice spacing a block contracts from without its centre
# reaching the density pole (T 0.4, h 2.5; the liquid window ends at 0.8231).
part_spinodal() {
  for s in 0.76 0.77 0.78 0.79 0.795 0.80 0.805 0.81 0.815 0.82; do
    run "spinodal/s$s" 1 input/stress/spinodal.toml --set drop.0.spacing=$s --set run.steps=3000 || true
  done
}

# T = 0.9: how large a block must be to keep a liquid core.
part_hot() {
  run "hot/n20" 1 input/stress/hot.toml --set "domain.min=[-150.0, -150.0]" --set "domain.max=[150.0, 150.0]" || true
  run "hot/n40" 1 input/stress/hot.toml --set "drop.0.n=[40, 40]" \
    --set "domain.min=[-150.0, -150.0]" --set "domain.max=[150.0, 150.0]" || true
}

# Energy mode: what keeps a stretched particle above T = 0.
part_energy() {
  for k in 1.0 3.0 10.0; do
    run "energy/eight-kappa$k" 1 input/stress/eight-drops.toml --set conduction.kappa=$k || true
  done
  run "energy/eight-kappa1.0-long" 1 input/stress/eight-drops.toml --set conduction.kappa=1.0 \
    --set 'material.caloric_density="long"' || true
  run "energy/inviscid-long" 1 input/stress/inviscid-energy.toml --set 'material.caloric_density="long"' || true
  run "energy/adaptive-2x-short" 1 input/stress/adaptive-2x.toml --set 'material.caloric_density="short"' || true
  # The energy budget's error is the integrator's: halve the step.
  run "energy/eight-dt0.01" 1 input/stress/eight-drops.toml --set time.dt_max=0.01 || true
}

# The fuzzing of tests/scene/fuzz.rs and tests/io/files.rs, with the outcome counts
# they print (fixed seeds: the same counts on every run).
part_fuzz() {
  echo "stability: fuzz (cargo test --test scene --test io -- fuzz:: files::)" >&2
  cargo test --release --locked --quiet --test scene --test io -- fuzz:: files:: --nocapture --test-threads=1 \
    > "$root/fuzz.log" 2>&1 || { cat "$root/fuzz.log" >&2; exit 1; }
}

parts=("$@")
[ ${#parts[@]} -gt 0 ] || parts=(scenes speed spinodal hot energy fuzz)
for p in "${parts[@]}"; do
  declare -F "part_$p" >/dev/null || { echo "unknown part '$p' (scenes speed spinodal hot energy fuzz)" >&2; exit 2; }
  "part_$p"
done
$py scripts/stability/report.py "$root" > docs/stability.md
echo "stability: docs/stability.md written" >&2
