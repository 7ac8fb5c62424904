#!/usr/bin/env bash
# Validation against Bai et al. 2015 and docs/model.md. Each case runs its
# scenes with `mpirun -n 2`, analyses them with scripts/validate/<case>.py
# (numpy, h5py, matplotlib in .venv; impact events, fragments, contact angles
# from `dropmpi analyse`, docs/analysis.md, through scripts/droptools), which
# writes out/validate/<case>/results.json and figures under
# docs/figures/validation/ (or $VALIDATE_FIGURES); then docs/validation.md is
# rebuilt from every results.json present.
#
#   scripts/validate.sh                 every case (about 80 minutes on 2 cores, and
#                                       about 35 more for liquid's five variants)
#   scripts/validate.sh laplace impact  some cases
#   REUSE=1 scripts/validate.sh ...     analyse existing runs again
#
# Cases: formation laplace oscillation coalescence impact sweeps sessile walls
# accuracy liquid wetting angles hysteresis (oscillation, coalescence, accuracy and liquid use the gamma
# that laplace measures; accuracy also writes docs/accuracy-cost.md; liquid runs
# every model variant of issue 13, LIQUID_VARIANTS="paper wendland" some,
# about 35 minutes for all five)
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/prelude.sh
reuse="${REUSE:-0}"
ranks="${RANKS:-2}"
root=out/validate
mkdir -p "$root" docs/figures/validation

# run NAME SCENE [--set k=v]...: one run into $root/NAME unless reused.
# With REUSE=1 a run stopped by SIGTERM (run-status "4 ...", e.g. at the end of a
# session: `kill -TERM` its mpirun) continues from its checkpoint.h5, bit for
# bit, appending to its log; its wall-clock then adds the first part's (from
# its start to the checkpoint).
run() {
  local name=$1 scene=$2; shift 2
  local out="$root/$name" restart=() before=0
  if [ "$reuse" = 1 ] && grep -q '^4 ' "$out/run-status" 2>/dev/null && [ -f "$out/checkpoint.h5" ]; then
    restart=(--restart "$out/checkpoint.h5")
    if [ -f "$out.started" ]; then before=$(( $(stat -c %Y "$out/checkpoint.h5") - $(cat "$out.started") )); fi
    echo "validate: $name (continued from its checkpoint)" >&2
  else
    if [ "$reuse" = 1 ] && [ -f "$out/diagnostics.csv" ]; then return 0; fi
    rm -rf "$out"
    echo "validate: $name" >&2
    date +%s > "$out.started"
    : > "$out.log"
  fi
  local started; started=$(date +%s.%N)
  if ! RUST_LOG=info "${mpirun[@]}" -n "$ranks" "$bin" "$scene" --output "$out" "$@" ${restart[@]+"${restart[@]}"} >> "$out.log" 2>&1; then
    # A run that stops (exit 3) or is refused (exit 2) is a result too; the
    # analysis reads its log.
    grep -q '^error:' "$out.log" || { cat "$out.log" >&2; exit 1; }
  fi
  # Wall-clock of the whole job (start-up and relaxation included) and the
  # rank count, for the cost columns of docs/accuracy-cost.md.
  echo "$(date +%s.%N) $started $ranks $before" | awk '{printf "{\"seconds\": %.2f, \"ranks\": %d}\n", $1 - $2 + $4, $3}' > "$out.cost.json"
}

case_formation() {
  run formation input/formation.toml
  $py scripts/validate/formation.py "$root"
}

# The paper's model into laplace/, and each variant of LAPLACE_VARIANTS (the
# liquid case's names, below; default: the one the impact scenes ship with)
# into laplace-VARIANT/: their gamma(T, h) rows go into src/scene/surface_tension.csv.
case_laplace() {
  local v dir sets
  for v in paper ${LAPLACE_VARIANTS-$impact_variant}; do
    [ -n "${liquid_variant[$v]+set}" ] || { echo "validate: unknown variant '$v' (${liquid_variant_names[*]})" >&2; exit 2; }
    dir=laplace; [ "$v" = paper ] || dir="laplace-$v"
    mkdir -p "$root/$dir"
    mapfile -t sets < <(liquid_sets "$v" 1)
    for h in 2.5 3.0; do
      for t in 0.3 0.4 0.5; do
        for d in 18.05 25.5 36.1 51.1; do
          run "$dir/h$h-T$t-d$d" input/validate/laplace.toml \
            --set material.h=$h --set material.temperature=$t --set drop.0.diameter=$d ${sets[@]+"${sets[@]}"}
        done
      done
    done
    $py scripts/validate/laplace.py "$root" "$dir"
  done
}

case_oscillation() {
  run oscillation/run input/validate/oscillation.toml
  # Two more radii: the period's scaling with R tells capillary (R^1.5) from
  # elastic (R^1) restoring forces.
  run oscillation/d25.5 input/validate/oscillation.toml --set drop.0.diameter=25.5 --set run.steps=40000
  run oscillation/d51.1 input/validate/oscillation.toml --set drop.0.diameter=51.1 --set run.steps=70000
  # A larger amplitude: a restoring force that yields (elastic at small
  # strain) would lengthen the period towards the capillary one.
  run oscillation/stretch1.3 input/validate/oscillation.toml --set drop.0.stretch=1.3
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
  # A snapshot every 0.25 ms at the dt cap 0.05 (events are timed to the snapshot
  # interval, docs/analysis.md): every 20 (D / 19.8)^1.5 steps.
  for d in 19.8 39.6 79.2; do
    run "impact/d$d" input/impact.toml --set drop.0.diameter=$d \
      --set output.snapshot_every="$(awk -v d=$d 'BEGIN {printf "%d", 20 * (d / 19.8) ^ 1.5 + 0.5}')"
  done
  $py scripts/validate/impact.py "$root"
}

# Paper Fig. 15 and 16 at D 79.2 (0.8 m/s and 1x water are impact/d79.2).
case_sweeps() {
  [ -f "$root/impact/d79.2/diagnostics.csv" ] || run impact/d79.2 input/impact.toml --set drop.0.diameter=79.2 \
    --set output.snapshot_every=160
  for u in 0.3 0.65; do
    run "sweeps/speed$u" input/impact.toml --set "units.speed=\"$u m/s\""
  done
  for nu in 3 10; do
    run "sweeps/nu$nu" input/impact.toml --set "units.kinematic_viscosity=\"$nu cSt\""
  done
  $py scripts/validate/sweeps.py "$root"
}

# The static contact angle: a drop set down on the wall at rest settles
# under gravity (Bo of the 2.8 mm water drop). Static, so the viscosity only
# sets how fast it settles: 100x water damps the oscillations within the run.
case_sessile() {
  for d in 39.6 56.0; do
    run "sessile/d$d" input/impact.toml --set drop.0.diameter=$d --set 'units.speed="0.01 m/s"' \
      --set 'units.kinematic_viscosity="100 cSt"' --set 'units.end="150 ms"' --set output.snapshot_every=2000
  done
  $py scripts/validate/sessile.py "$root"
}

# Wall strength at each resolution (docs/model.md, the wall), to 56 ms, and the
# paper's literal scene (its wall c_r = 1.5 is refused; run anyway, it leaks).
# Snapshots at the scene's interval: the events come from them (dropmpi analyse).
case_walls() {
  for d in 19.8 39.6 79.2; do
    for c in 10 30 100; do
      if [ "$d-$c" = 79.2-30 ] && [ -f "$root/impact/d79.2/diagnostics.csv" ]; then continue; fi
      run "walls/d$d-c$c" input/impact.toml --set drop.0.diameter=$d --set wall.strength=$c
    done
  done
  run walls/paper input/impact-paper.toml
  run walls/paper-warn input/impact-paper.toml --set wall.barrier_check=warn
  $py scripts/validate/walls.py "$root"
}

# Accuracy against cost (docs/accuracy-cost.md) and the convergence reruns:
# each run changes one setting of the shipped coalescence (reduced units) or
# impact (to 15 ms, past the maximum spread) scene.
case_accuracy() {
  local quiet="--set output.snapshot_every=1000000"
  for d in 14.0 19.8 28.0 39.6; do
    # KE maximum 6 is near t = 300 at D 19.8 and needs 15 more to count; the
    # period grows as D^1.5.
    local end; end=$(awk -v d=$d 'BEGIN {printf "%.1f", 360 * (d / 19.8) ^ 1.5}')
    run "accuracy/coal-d$d" input/coalescence.toml $quiet --set drop.0.diameter=$d --set drop.1.diameter=$d --set run.end_time=$end
  done
  local c19="input/coalescence.toml $quiet --set run.end_time=330"
  run accuracy/coal-h3.0 $c19 --set material.h=3.0
  run accuracy/coal-dt0.02 $c19 --set time.dt=0.02
  run accuracy/coal-dt0.005 $c19 --set time.dt=0.005
  run accuracy/coal-adaptive $c19 --set time.mode=adaptive
  # The impact's events come from its snapshots (dropmpi analyse), to their
  # interval: a snapshot about every 0.05 ms at the dt cap 0.05 (0.6 % of the
  # paper's 8.4 ms), i.e. every 4 (D / 19.8)^1.5 steps (the time unit shrinks
  # as D^-1.5 under We matching).
  every() { awk -v d="$1" 'BEGIN {printf "%d", 4 * (d / 19.8) ^ 1.5 + 0.5}'; }
  local i15=(input/impact.toml --set 'units.end="15 ms"')
  for d in 19.8 39.6 56.0 79.2 112.0; do
    # Larger drops take longer to relax (the sound crossing time grows with D).
    local relax; relax=$(awk -v d=$d 'BEGIN {printf "%d", (d > 79.2 ? 2000 * d / 79.2 : 2000)}')
    run "accuracy/imp-d$d" "${i15[@]}" --set drop.0.diameter=$d --set relax.steps=$relax --set output.snapshot_every="$(every $d)"
  done
  local i79=("${i15[@]}" --set output.snapshot_every="$(every 79.2)")
  run accuracy/imp-h3.0 "${i79[@]}" --set material.h=3.0
  run accuracy/imp-fixed0.05 "${i79[@]}" --set time.mode=fixed --set time.dt=0.05
  run accuracy/imp-fixed0.025 "${i79[@]}" --set time.mode=fixed --set time.dt=0.025
  run accuracy/imp-uncapped "${i79[@]}" --set time.dt_max=1.0
  $py scripts/validate/accuracy.py "$root" docs/accuracy-cost.md
}

# A liquid, not a polycrystal (issue 13, docs/model.md §25): mode-2 oscillation
# at three radii (implied gamma, damping, the shape at rest), a smaller stretch,
# the bulk |psi6| and interdiffusion in coalescence, for each model variant.
# LIQUID_VARIANTS="paper wendland" picks some (default: all, in this order,
# cheapest first). A variant is its list of --set key=value; `drop.*.` stands
# for every drop of the scene (coalescence has two).
liquid_variant_names=(paper noise0.005 noise0.005-f0.02 noise0.002-f0.02 noise0.02-f0.02 wendland wendland-noise neighbours2 shifting)
declare -A liquid_variant=(
  [paper]=""                                   # Lucy kernel, the paper's model
  # Weak pair noise ([pair_noise], physics/pair_noise.rs; the section is made by --set):
  # kinetic temperature k T_n and friction gamma (default 0.1).
  [noise0.005]="pair_noise.temperature=0.005"
  [noise0.005-f0.02]="pair_noise.temperature=0.005 pair_noise.friction=0.02"
  [noise0.002-f0.02]="pair_noise.temperature=0.002 pair_noise.friction=0.02"
  # The impact's choice: with the beta viscosity and water's viscosity of the
  # impact scene the kinetic temperature stays well below k T_n (0.005 froze there).
  [noise0.02-f0.02]="pair_noise.temperature=0.02 pair_noise.friction=0.02"
  [wendland]='material.kernel="wendland"'      # Wendland C2 kernel
  [wendland-noise]='material.kernel="wendland" pair_noise.temperature=0.005 pair_noise.friction=0.02'
  # Twice the neighbours at fixed h and H: half the mass, spacing and core range
  # scaled by sqrt(0.5) (the same lattice density and core per unit volume).
  [neighbours2]="material.mass=0.5 drop.*.spacing=0.5657 anti_clumping.range=0.495"
  # Fickian particle shifting at its default A = 0.001 per step ([shifting], physics/shifting.rs).
  [shifting]="shifting.coefficient=0.001"
)
# The variant input/impact.toml ships with (docs/validation.md, the liquid case):
# its gamma(T, h) is measured by the Laplace case too.
impact_variant=noise0.02-f0.02
# liquid_sets VARIANT NDROPS: the variant's keys as --set arguments, drop.*. once per drop.
liquid_sets() {
  local kv k keys
  read -r -a keys <<< "${liquid_variant[$1]}"
  for kv in ${keys[@]+"${keys[@]}"}; do
    if [[ $kv == drop.\*.* ]]; then
      for ((k = 0; k < $2; k++)); do printf '%s\n' --set "drop.$k.${kv#drop.\*.}"; done
    else
      printf '%s\n' --set "$kv"
    fi
  done
}
case_liquid() {
  local variants v sets
  read -r -a variants <<< "${LIQUID_VARIANTS:-${liquid_variant_names[*]}}"
  for v in "${variants[@]}"; do
    [ -n "${liquid_variant[$v]+set}" ] || { echo "validate: unknown liquid variant '$v' (${liquid_variant_names[*]})" >&2; exit 2; }
    mkdir -p "$root/liquid/$v"
  done
  local l=input/validate/liquid.toml
  # Runs cheapest first, each for every variant: a study cut short still
  # compares the variants. End times: about four damping times R^2 / (4 nu)
  # (500, and the scene's 1000 at diameter 36.1); the largest drop, whose
  # q_rest is not judged, three (1500). Snapshots every 1 (d25.5) or 2 time units.
  local -a runs=(
    "mode2-d25.5|1|$l --set drop.0.diameter=25.5 --set run.end_time=500 --set output.snapshot_every=20"
    "mode2-d36.1|1|$l"
    "stretch1.02-d36.1|1|$l --set drop.0.stretch=1.02"
    # input/coalescence.toml made isothermal ([pair_noise] needs [thermostat]), to
    # t = 500 with snapshots every 50: the start and the end for the crossing.
    "coalescence|2|input/validate/liquid-coalescence.toml"
    "mode2-d51.1|1|$l --set drop.0.diameter=51.1 --set run.end_time=1500"
    # At rest with the impact scene's dissipation: the beta viscosity and about
    # water's viscosity (input/impact.toml's, 0.04): they cool the particles'
    # motion that the noise keeps, so the noise a liquid needs is larger there.
    "rest-impact-d36.1|1|$l --set drop.0.stretch=1.0 --set run.end_time=300 --set output.snapshot_every=2000 --set artificial_viscosity={} --set artificial_viscosity.beta=1.0 --set viscosity.shear=0.04"
  )
  local spec name drops args
  for spec in "${runs[@]}"; do
    IFS='|' read -r name drops args <<< "$spec"
    for v in "${variants[@]}"; do
      mapfile -t sets < <(liquid_sets "$v" "$drops")
      # shellcheck disable=SC2086
      run "liquid/$v/$name" $args "${sets[@]}"
    done
  done
  $py scripts/validate/liquid.py "$root"
}

# The wetting wall (docs/model.md, the wetting wall): sessile drops with
# gravity off (input/validate/wetting.toml, the impact's liquid and wall core)
# at each a_w/a of WETTING_AW for each wall shape of WETTING_WALLS, at D 39.6
# (end time 1000: the angle has settled by t 400); wetting.py fits the angles
# and writes src/scene/contact_angle.csv (rebuild the binary before the angles
# case, which uses the table and checks it at D 79.2 too). WETTING_AW_LARGE
# adds D 79.2 runs (end 2000; about 10 minutes each on 2 cores) to the report.
case_wetting() {
  local shape x
  for shape in ${WETTING_WALLS:-particles plane}; do
    for x in ${WETTING_AW:-0 0.001 0.002 0.003 0.006 0.01 0.03 0.06 0.1 0.15 0.2 0.25 0.35 0.45}; do
      run "wetting/$shape-d39.6-x$x" input/validate/wetting.toml --set "wall.shape=\"$shape\"" \
        --set "wall.a_w=$(awk "BEGIN{print $x * 2.0}")" --set run.end_time=1000
    done
    for x in ${WETTING_AW_LARGE:-}; do
      run "wetting/$shape-d79.2-x$x" input/validate/wetting.toml --set "wall.shape=\"$shape\"" \
        --set "wall.a_w=$(awk "BEGIN{print $x * 2.0}")" --set drop.0.diameter=79.2 --set run.end_time=2000
    done
  done
  $py scripts/validate/wetting.py "$root" calibrate
}

# Every asked angle through wall.contact_angle (the binary's table) on
# input/sessile.toml, at D 39.6 (to t 1000) and 79.2 (to t 1600, about 8
# minutes each on 2 cores; ANGLES_SMALL_ONLY=1 skips them), for each wall
# shape of ANGLE_WALLS.
case_angles() {
  local shape angle
  for shape in ${ANGLE_WALLS:-particles plane}; do
    for angle in 90 100 120 150 170; do
      run "angles/$shape-d39.6-t$angle" input/sessile.toml --set "wall.shape=\"$shape\"" \
        --set "wall.contact_angle=$angle" --set run.end_time=1000
      [ -n "${ANGLES_SMALL_ONLY:-}" ] && continue
      run "angles/$shape-d79.2-t$angle" input/sessile.toml --set "wall.shape=\"$shape\"" \
        --set "wall.contact_angle=$angle" --set drop.0.diameter=79.2 --set run.end_time=1600
    done
  done
  $py scripts/validate/wetting.py "$root" angles
}

# Contact-angle hysteresis and sliding: the drop of input/sessile.toml (100 deg)
# driven along the wall by a body force g (gravity tilted by 90 deg) for each
# wall shape; hysteresis.py reads the advancing (right) and receding (left)
# angles (dropmpi analyse, side_angles_deg) and the drop's speed.
case_hysteresis() {
  local shape g list
  for shape in particles plane; do
    list="${HYSTERESIS_G:-0.00003 0.0001 0.0003}"
    # A drop on the frictionless plane wall accelerates as g t: the largest g
    # would carry it off the wall's end within the run.
    [ "$shape" = plane ] && list="${HYSTERESIS_G_PLANE:-0.00003 0.0001}"
    for g in $list; do
      run "hysteresis/$shape-g$g" input/sessile.toml --set "wall.shape=\"$shape\"" --set 'gravity={}' \
        --set "gravity.g=$g" --set gravity.incline=90 --set run.end_time=1000 --set output.snapshot_every=500
    done
  done
  $py scripts/validate/hysteresis.py "$root"
}

# The impact's snapshot interval: every 0.25 ms at the dt cap 0.05 (events are
# timed to the snapshot interval, docs/analysis.md), i.e. every 20 (D / 19.8)^1.5
# steps (the time unit shrinks as D^-1.5 under We matching); IMPACT_EVERY D [K]
# gives K times that.
impact_every() { awk -v d="$1" -v k="${2:-1}" 'BEGIN {printf "%d", k * 20 * (d / 19.8) ^ 1.5 + 0.5}'; }
# impact_size D: the --set keys of input/impact.toml at drop diameter D. A
# larger drop relaxes longer (the sound crossing time grows with D), and above
# D 79.2 the wall and box grow with D (the film spreads in proportion).
impact_size() {
  awk -v d="$1" 'BEGIN {
    s = (d > 79.2 ? d / 79.2 : 1)
    printf "--set drop.0.diameter=%s --set relax.steps=%d", d, 2000 * s
    if (s > 1) printf " --set wall.x=[%.1f,%.1f] --set domain.min=[%.1f,-100.0] --set domain.max=[%.1f,%.1f]", -600 * s, 600 * s, -700 * s, 700 * s, 700 * s
  }'
}

# The shipped impact converged (issue 15): the drop of input/impact.toml at
# D 79.2 (the impact case's run), 112 and 158.4 (CONVERGE_D), and D 79.2 at half
# the time step (cap and Courant number halved), to 56 ms each; converge.py
# tabulates the main drop's events against resolution with a Richardson
# extrapolation. D 158.4 takes about an hour on 2 cores.
case_converge() {
  local d
  # shellcheck disable=SC2046
  [ -f "$root/impact/d79.2/diagnostics.csv" ] || run impact/d79.2 input/impact.toml $(impact_size 79.2) \
    --set output.snapshot_every="$(impact_every 79.2)"
  for d in ${CONVERGE_D:-158.4 112.0}; do
    # shellcheck disable=SC2046
    run "converge/d$d" input/impact.toml $(impact_size "$d") --set output.snapshot_every="$(impact_every "$d")"
  done
  # shellcheck disable=SC2046
  run converge/d79.2-dt2 input/impact.toml $(impact_size 79.2) --set time.dt_max=0.025 --set time.cfl=0.125 \
    --set output.snapshot_every="$(impact_every 79.2 2)"
  $py scripts/validate/converge.py "$root"
}

# Beyond the paper (issue 15): the D 79.2 impact on 150 and 170 deg walls at
# 0.8 m/s, and on the 170 deg wall at 0.65 and 0.3 m/s too (the contact time of
# a bouncing drop, Richard, Clanet & Quere 2002); 100 deg is the impact case's
# run. rebound.py reports which rebound, the contact time and the restitution.
case_rebound() {
  local angle u
  for angle in ${REBOUND_ANGLES-170 150}; do
    # shellcheck disable=SC2046
    run "rebound/t$angle-u0.8" input/impact.toml $(impact_size 79.2) --set "wall.contact_angle=$angle" \
      --set output.snapshot_every="$(impact_every 79.2)"
  done
  for u in ${REBOUND_SPEEDS-0.65 0.3}; do
    # shellcheck disable=SC2046
    run "rebound/t170-u$u" input/impact.toml $(impact_size 79.2) --set wall.contact_angle=170 \
      --set "units.speed=\"$u m/s\"" --set output.snapshot_every="$(impact_every 79.2)"
  done
  $py scripts/validate/rebound.py "$root"
}

cases=("$@")
all=(formation laplace oscillation coalescence impact converge rebound sweeps sessile walls accuracy liquid wetting angles hysteresis)
[ ${#cases[@]} -eq 0 ] && cases=("${all[@]}")
for c in "${cases[@]}"; do
  declare -F "case_$c" >/dev/null || { echo "validate: unknown case '$c' (${all[*]})" >&2; exit 2; }
  mkdir -p "$root/$c"
  "case_$c"
done
$py scripts/validate/report.py "$root" docs/validation.md
# The shipped impact's verdict in README.md, input/impact.toml and the user guide.
if [ -f "$root/impact/d79.2/scene.toml" ]; then $py scripts/validate/verdicts.py "$root"; fi
