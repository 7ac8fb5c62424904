#!/usr/bin/env bash
# Runs the 2D impact variants behind docs/impact-notes.md and regenerates that
# page: how far each run gets, its largest density, how it ended, and the main
# drop's events (`dropmpi analyse`, docs/analysis.md).
# Usage: scripts/impact-scan.sh          (about 4 minutes on this machine)
#        scripts/impact-scan.sh --full   (adds the shipped impact to its end: about 15 minutes)
#        add --reuse to analyse the runs already in out/impact-scan again
# Needs what scripts/prelude.sh sets up: MPICH and HDF5, a release build (or
# $DROPMPI_BIN, which must have `dropmpi analyse`), and .venv with numpy, h5py
# and matplotlib for the analysis and figures (scripts/droptools).
set -uo pipefail
cd "$(dirname "$0")/.."
full=0; reuse=0
for arg in "$@"; do
  case $arg in
    --full) full=1 ;;
    --reuse) reuse=1 ;;  # analyse the runs already in out/impact-scan (same flags as before)
    *) echo "usage: $0 [--full] [--reuse]" >&2; exit 2 ;;
  esac
done
. scripts/prelude.sh
mkdir -p docs/figures
out=out/impact-scan
[ $reuse -eq 0 ] && rm -rf "$out"
mkdir -p "$out"
: > "$out/cases.tsv"

run_case() { # name, description, scene, args...
  local name=$1 what=$2 scene=$3; shift 3
  local log="$out/$name.log"
  if [ $reuse -eq 0 ] || [ ! -f "$log" ]; then
    RUST_LOG=info "$bin" "$scene" --output "$out/$name" "$@" >"$log" 2>&1
  fi
  printf '%s\t%s\n' "$name" "$what" >> "$out/cases.tsv"
}

base=input/impact.toml
small=(--set drop.0.diameter=19.8 --set 'domain.min=[-200.0,-10.0]' --set 'domain.max=[200.0,300.0]' --set 'wall.x=[-150.0,150.0]')
if [ $full -eq 1 ]; then
  run_case shipped "input/impact.toml as shipped (diameter 79.2)" $base
else
  run_case shipped "input/impact.toml as shipped (diameter 79.2), to 12 ms" $base --set 'units.end="12 ms"'
fi
run_case d39       "diameter 39.6, to 12 ms" $base --set drop.0.diameter=39.6 --set 'units.end="12 ms"'
run_case d20       "diameter 19.8" $base "${small[@]}"
run_case v030      "diameter 19.8, 0.3 m/s" $base "${small[@]}" --set 'units.speed="0.3 m/s"'
run_case v050      "diameter 19.8, 0.5 m/s" $base "${small[@]}" --set 'units.speed="0.5 m/s"'
run_case range15   "diameter 19.8, wall.range 1.5" $base "${small[@]}" --set wall.range=1.5
run_case range20   "diameter 19.8, wall.range 2.0" $base "${small[@]}" --set wall.range=2.0
run_case beta2     "diameter 19.8, artificial_viscosity.beta 2" $base "${small[@]}" --set artificial_viscosity.beta=2.0
run_case beta4     "diameter 19.8, artificial_viscosity.beta 4" $base "${small[@]}" --set artificial_viscosity.beta=4.0
run_case limit999  "diameter 19.8, run.density_limit 0.999" $base "${small[@]}" --set run.density_limit=0.999
# A flat-bottomed drop: a 22x22 block (484 particles) relaxed, from a scene file made here.
sed -e 's/^shape = "disk"/shape = "block"/' -e 's/^diameter = 79.2/n = [22, 22]/' $base > "$out/block.toml"
run_case block999  "22x22 block relaxed (flat bottom), run.density_limit 0.999" "$out/block.toml" \
  --set run.density_limit=0.999 --set 'domain.min=[-2000.0,-10.0]' --set 'domain.max=[2000.0,2000.0]' --set 'wall.x=[-1500.0,1500.0]'

# The page: every number from the runs (their logs and `dropmpi analyse`).
"$py" - "$out" "$full" > docs/impact-notes.md <<'PY' || { echo "impact-scan: the analysis failed" >&2; exit 1; }
import re
import sys
import tomllib

sys.path.insert(0, "scripts")
from droptools.analysis import AnalysisError, analyse, events, impact_summary
from droptools import figures

out, full = sys.argv[1], sys.argv[2] == "1"
cases = [l.rstrip("\n").split("\t") for l in open(f"{out}/cases.tsv") if l.strip()]


def log(name):
    return open(f"{out}/{name}.log").read()


def number(text, pattern):
    m = re.search(pattern + r" ([-0-9.eE+]+)", text)
    return float(m.group(1)) if m else None


def ending(text):
    err = next((l for l in text.splitlines() if l.startswith("error:")), None)
    if err is None:
        return "ran to the end" if "done:" in text else "incomplete (no end line in its log)"
    m = re.search(r"unstable at (step \d+): particle (\d+): ([a-z]+)", err)
    if m:
        return f"stopped at {m.group(1)} (particle {m.group(2)}, {m.group(3)})"
    if "left the domain" in err:
        return "stopped: a particle left the domain"
    return "stopped: " + err[len("error: "):][:100]


rows, info = [], {}
for name, what in cases:
    text = log(name)
    fluid = re.search(r"\((\d+) fluid\)", text)
    r = dict(what=what, fluid=fluid.group(1) if fluid else "-", U=number(text, r"reduced U"), We=number(text, r"We"),
             gamma=number(text, r"model gamma"), rho=number(text, r"liquid density at T0 ="),
             ending=ending(text), a=None)
    try:
        r["a"] = analyse(f"{out}/{name}")
    except AnalysisError as e:
        r["error"] = str(e)
    info[name] = r
    a = r["a"]
    if a is None:
        rows.append(f"| {what} | {r['fluid']} | {r['U'] or '-'} | - | - | - | - | - | {r['ending']}; analysis: {r['error'][-80:]} |")
        continue
    m = a["main_drop"]
    end = a["run"]["end_ms"]
    spread = "-" if m["max_spread_mm"] is None else f"{m['max_spread_mm']:.2f} at {m['max_spread_ms']:.2f}"
    lift = "-" if m["lift_off_ms"] is None else f"{m['lift_off_ms']:.2f}"
    rows.append(f"| {what} | {r['fluid']} | {r['U']:.4f} | {end:.2f} | {a['checks']['max_density']:.4f} | {spread} | {lift} | "
                f"{a['fragments']['max_count']} | {r['ending']} |")


def event_table(name):
    """The main drop's events (ms after first contact, mm) and its fragments, from the JSON."""
    a = info[name]["a"]
    if a is None:
        return f"No analysis: {info[name]['error']}\n"
    end = a["run"]["end_ms"] - (a["run"]["first_contact_ms"] or 0.0)
    lines = ["| event of the main drop | time after first contact (ms) | size (mm) |", "|---|---|---|"]
    for e in events(a):
        if e["time"] is None:
            lines.append(f"| {e['name']} | not within the run (it ends {end:.2f} ms after first contact) | |")
        else:
            size = "" if e["size_mm"] is None else f"{e['size_mm']:.2f}" + (" (bottom above the wall)" if e["name"] == "apex" else "")
            lines.append(f"| {e['name']} | {e['ms']:.2f} | {size} |")
    m, fr = a["main_drop"], a["fragments"]
    for label, key in (("main drop's share of the fluid at lift-off", "lift_off_mass_fraction"),
                       ("main drop's share at the apex", "apex_mass_fraction"), ("main drop's share at the end", "mass_fraction_last")):
        if m.get(key) is not None:
            lines.append(f"| {label} | | {100 * m[key]:.0f} % |")
    lines.append(f"| fragments: at the end, most at once | | {fr['count']}, {fr['max_count']} |")
    lines.append(f"| most fluid outside the main drop; largest fragment | | {100 * fr['max_mass_fraction']:.1f} %, "
                 f"{100 * fr['largest_fragment_fraction']:.1f} % |")
    if fr["first_ms"] is not None:
        lines.append(f"| the main drop first holds less than 99 % of the fluid | {fr['first_ms']:.2f} | |")
    return "\n".join(lines) + f"\n\nIn words: {impact_summary(a)}.\n"


def figure(name, png):
    a = info[name]["a"]
    if a is not None and info[name]["ending"] == "ran to the end":
        figures.fig_sequence(a, f"{out}/{name}", png)
        return True
    return False


w = print
ref = info.get("d20") or next(iter(info.values()))
w("# The 2D impact at 0.8 m/s: what the model does")
w("")
w("Generated by `scripts/impact-scan.sh` (every number below comes from its runs: their logs and "
  "`dropmpi analyse`, docs/analysis.md). Each row is `input/impact.toml` with the overrides named: a 2.8 mm "
  "water drop at 0.8 m/s mapped by We, Re and Bo with the model's gamma"
  + (f" = {ref['gamma']} (the runs' log; docs/validation.md measures it)" if ref["gamma"] else "") +
  " (so the reduced speed depends on the drop's size in particles), a Hoover-core wall, isothermal, beta = 1, "
  "anti-clumping core, and the default stop at density 0.99/b. \"diameter\" is the lattice disk's diameter at "
  "spacing 0.8 before relaxation. Max spread and lift-off are the main drop's (the largest cluster), in ms "
  "after its first contact.")
w("")
w("| case | fluid particles | reduced U | simulated ms | max density | max spread (mm) at (ms) | lift-off (ms) | fragments (most at once) | how it ended |")
w("|---|---|---|---|---|---|---|---|---|")
w("\n".join(rows))
w("")
shipped = info.get("shipped")
w(f"## The shipped impact ({shipped['fluid']} particles, 0.8 m/s)" if shipped else "## The shipped impact")
w("")
if full and shipped:
    w(event_table("shipped"))
    w(f"Paper (section 4, Fig. 13): maximum spread at {figures.PAPER_MAX_SPREAD_MS} ms, rebound apex at "
      f"{figures.PAPER_APEX_MS} ms, then a second, smaller spread.")
    if figure("shipped", "docs/figures/impact.png"):
        w("")
        w("![the shipped impact at its stages, coloured by cluster](figures/impact.png)")
else:
    w("Run `scripts/impact-scan.sh --full` for the shipped impact to its end (docs/validation.md has it at three "
      "resolutions).")
w("")
v = info.get("v030")
w(f"## The paper-sized drop ({v['fluid']} particles) at 0.3 m/s" if v else "## The paper-sized drop at 0.3 m/s")
w("")
if v:
    w(event_table("v030"))
    if figure("v030", "docs/figures/impact-484-0.3ms.png"):
        w("![the paper-sized drop at 0.3 m/s at its stages, coloured by cluster](figures/impact-484-0.3ms.png)")
w("")

# Why the contact zone reaches the pole: the sound speed and the shock density of the EOS.
rho1 = ref["rho"]
mat = tomllib.load(open(f"{out}/{cases[0][0]}/scene.toml", "rb"))["material"]  # the resolved scene: a, b, k, T
A, B, K, T = mat["a"], mat["b"], mat["k"], mat["temperature"]
p = lambda r: r * K * T / (1 - B * r) - A * r * r
if rho1:
    c2 = K * T / (1 - B * rho1) ** 2 - 2 * A * rho1
    U = ref["U"]
    w("## Why the contact zone reaches the pole")
    w("")
    w(f"The vdW fluid at T = {T} has a sound speed of only c = {c2 ** 0.5:.2f} (c^2 = dp/drho = {c2:.1f} at the "
      f"liquid density {rho1}), so the We-matched speed of the paper-sized drop, U = {U:.4f}, is a Mach number of "
      f"{U / c2 ** 0.5:.2f}: the model liquid is very compressible against this impact. The shock (Hugoniot) state "
      "of a velocity jump du into the wall, from the jump conditions with this EOS, at the runs' reduced speeds:")
    w("")
    w("| velocity jump du (a run's reduced U) | shock density | as a fraction of 1/b |")
    w("|---|---|---|")
    for du in sorted({r["U"] for r in info.values() if r["U"]}):
        lo, hi = rho1, 1 / B - 1e-7
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if (p(mid) - p(rho1)) * (1 / rho1 - 1 / mid) < du * du:
                lo = mid
            else:
                hi = mid
        w(f"| {du:.4f} | {lo:.4f} | {lo * B:.4f} |")
    w("")
    small = [(n, r) for n, r in info.items() if r["what"].startswith("diameter 19.8") and "m/s" not in r["what"]]
    small += [(n, r) for n, r in info.items() if n == "block999"]
    ran = [r["what"] for n, r in small if r["ending"] == "ran to the end"]
    other = [f"{r['what']} ({r['ending']})" for n, r in small if r["ending"] != "ran to the end"]
    w("The paper-sized drop at 0.8 m/s: " + ("ran to the end: " + "; ".join(ran) if ran else "none ran to the end") +
      ("; did not: " + "; ".join(other) if other else "") + " (table above). The reduced speed of a We-matched "
      "impact falls as 1/sqrt(D) at a fixed gamma (the table's U against the diameter).")
    w("")
    if ref["We"]:
        w(f"Why the film spreads so far: for a 2D drop on this frictionless (core-only) wall, an energy balance with no "
          f"dissipation, kinetic energy (rho U^2/2) pi R^2 into two free surfaces 2 gamma D_max, gives D_max / D = "
          f"pi We / 16, {3.141592653589793 * ref['We'] / 16:.1f} at We {ref['We']}. A 3D drop on a no-slip wall spreads "
          "far less; the paper's 2D spread is not that of this energy balance.")
PY
echo "wrote docs/impact-notes.md"
