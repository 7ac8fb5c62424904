#!/usr/bin/env python3
"""docs/stability.md from the runs of scripts/stability.sh (out/stability/*/*.json, written
by scripts/stability/analyse.py from `dropmpi analyse` and diagnostics.csv).

    scripts/stability/report.py out/stability > docs/stability.md

Needs numpy (scripts/prelude.sh makes .venv).
"""
import glob
import json
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from droptools.diagnostics import load_diagnostics  # noqa: E402


LIMITS_CSV = os.path.join(os.path.dirname(__file__), "..", "..", "src", "setup", "contact_speed_limits.csv")


def write_contact_speed_limits(measured):
    """Merge the measured (D, U) limits into src/setup/contact_speed_limits.csv
    (rows of sizes not rerun are kept) and say what changed."""
    lines = open(LIMITS_CSV).read().splitlines()
    comments = [l for l in lines if l.startswith("#")]
    old = {}
    for l in lines:
        if l and not l.startswith("#") and not l.startswith("diameter"):
            d, u = l.split(",")
            old[float(d)] = float(u)
    table = dict(old)
    table.update(measured)
    with open(LIMITS_CSV, "w") as f:
        f.write("\n".join(comments + ["diameter,reduced_speed"] + [f"{d:g},{u:.4f}" for d, u in sorted(table.items())]) + "\n")
    changed = [d for d, u in measured if old.get(d) != u]
    kept = sorted(d for d in old if d not in dict(measured))
    return ("  `src/setup/contact_speed_limits.csv` (the table of the warning) was written from these runs"
            + (f": changed at D {', '.join(f'{d:g}' for d in changed)}" if changed else ", unchanged")
            + (f"; not rerun here, kept: D {', '.join(f'{d:g}' for d in kept)}." if kept else "."))


root = sys.argv[1]


def load(name):
    path = os.path.join(root, name + ".json")
    return json.load(open(path)) if os.path.exists(path) else None


def fmt(x, spec=".3g"):
    if x is None:
        return "-"
    if isinstance(x, float) and x != x:
        return "-"
    return format(x, spec)


def outcome(r):
    """Finished, refused or stopped (with quantity, step, time)."""
    if r is None:
        return "not run"
    if r["panicked"]:
        return "**panic**"
    if r["exit"] == 0:
        return "finished"
    if r["exit"] == 2:
        return "refused (exit 2)"
    if r["exit"] == 3 and r.get("stop_quantity"):
        when = f"step {r['stop_step']}"
        return f"stopped: {r['stop_quantity']} at {when}"
    if r["exit"] == 124:
        return "**hang (timeout)**"
    return f"**exit {r['exit']}**"


def first_last(name):
    """The first and last rows of a run's diagnostics.csv, as dicts (or None, None)."""
    d = load_diagnostics(os.path.join(root, name), required=False)
    if d is None:
        return None, None
    return {k: float(v[0]) for k, v in d.items()}, {k: float(v[-1]) for k, v in d.items()}


def log_number(pattern, logs):
    """The first number a run log prints after `pattern` (None when no log does)."""
    for path in sorted(glob.glob(os.path.join(root, logs))):
        m = re.search(re.escape(pattern) + r" ([-0-9.eE+]+)", open(path).read())
        if m:
            return float(m.group(1))
    return None


LIQUID = log_number("liquid density at T0 =", "spinodal/*.log")  # the model's liquid at T 0.4 (its log)


def same_bits(a, b):
    """diagnostics.csv of two runs byte for byte."""
    pa, pb = (os.path.join(root, n, "diagnostics.csv") for n in (a, b))
    if not (os.path.exists(pa) and os.path.exists(pb)):
        return "-"
    return "yes" if open(pa, "rb").read() == open(pb, "rb").read() else "**no**"


def criteria(r):
    """The asserted criteria of tests/run/stress.rs, on one run."""
    if r is None or "max_density" not in r:
        return ["-"] * 6
    rho = f"{r['max_density']:.4f}" + ("" if r["max_density"] < r["pole"] else " **>= 1/b**")
    wall = str(r["behind_wall"])
    count = ("yes" if r.get("count_conserved") and r["ids_once"] and r["rows_constant"] else "**no**")
    if r["excluded"]:
        count += f" ({r['excluded']} excluded)"
    mom = fmt(r.get("momentum_rel"), ".1e") if r.get("free") else "(wall/gravity)"
    energy = fmt(r.get("energy_rel"), ".1e") if r.get("energy_mode") else "(isothermal)"
    nan = "**NaN**" if r["nan"] else "none"
    return [nan, rho, wall, count, mom, energy]


STRESSES = {
    "impact-2ms": "2D impact, 2 m/s (D 39.6, c_r 100)",
    "impact-4ms": "2D impact, 4 m/s (D 39.6, c_r 100)",
    "impact-8ms": "2D impact, 8 m/s (D 39.6, c_r 100)",
    "impact3d-2ms": "3D impact, 2 m/s (D 16, c_r 100)",
    "inviscid": "zero viscosity, isothermal coalescence",
    "inviscid-energy": "zero viscosity, energy mode",
    "cold": "T = 0.25 block (clumping range)",
    "hot": "T = 0.9 block (T_c = 1.185)",
    "spinodal": "lattice at spacing 0.82 (spinodal 0.8231)",
    "adaptive-2x": "adaptive dt started at 2x the stable step",
    "eight-drops": "eight drops colliding in vacuum",
    "wall-edge": "drop hitting the wall at the domain edge",
    "long": "10^5 steps, energy mode",
}

out = []
w = out.append
w("# Stability: hard cases and the limits found")
w("")
total = sum(json.load(open(p_)).get("seconds") or 0.0 for p_ in glob.glob(os.path.join(root, "*", "*.json")))
w(f"Generated by `scripts/stability.sh` (the runs behind this page took {total / 3600:.1f} hours of "
  "wall-clock on 2 cores, on a shared machine) and "
  "`scripts/stability/report.py` (this page) from `out/stability/`; do not edit by hand. "
  "The same scenes in short variants, with every criterion below asserted on 1 and 2 ranks, "
  "are `tests/run/stress.rs` in `scripts/test.sh` (`STRESS_LONG=1` runs the long scene to 10^5 steps).")
w("")
w("Every criterion is `dropmpi analyse`'s (docs/analysis.md): its run checks over the snapshots (fluid "
  "behind the wall, ids, rows, finite values) and its budget over the diagnostics rows (count, momentum, "
  "energy). Max density is the largest over the diagnostics rows and the snapshots, which for a stopped "
  "run end with its last good state (the value that stopped it is in its error line).")
w("")
w("What every run must do: end normally, or stop with the documented error (exit 3, one `error:` line "
  "naming the step, the particle and the quantity, the last good state written, `run-status` saying "
  "`3 unstable: ...`) -- never panic, hang or go on with garbage. Criteria: no NaN in the diagnostics; "
  "the densest particle below the pole 1/b = 2 (runs stop at `run.density_limit` = 0.99/b); no fluid "
  "particle below the wall's bottom row over its extent, in any snapshot; the particle count conserved "
  "(fluid plus excluded, every id once in every snapshot); without wall and gravity the momentum "
  "constant to rounding (drift relative to the fluid's mass times its r.m.s. speed, asserted <= 1e-10); "
  "in energy mode the energy budget (total energy plus what excluded particles carried out) closed: "
  "the largest |E(t) - E(0)| / |E(0)| (tolerances per scene in `tests/run/stress.rs`: 1e-7 long run, "
  "1e-6 inviscid energy mode, 5e-4 adaptive-2x, 1e-3 eight drops).")
w("")
w("## Every hard case (`input/stress/`), full length")
w("")
w("| scene | what it stresses | 1 rank | 2 ranks | 1 = 2 bits | NaN | max density | behind wall | count kept | momentum drift | energy error | t at the end (last good state) | s (2 ranks) |")
w("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for path in sorted(glob.glob(os.path.join(root, "scenes", "*-r1.json"))):
    name = os.path.basename(path)[: -len("-r1.json")]
    if name == "beyond-spinodal":
        continue
    r1, r2 = load(f"scenes/{name}-r1"), load(f"scenes/{name}-r2")
    c = criteria(r2 or r1)
    t = (r2 or r1)
    tend = f"{t['end_time']:.2f}" if t and t.get("end_time") is not None else "-"
    if t and t.get("end_time_ms") is not None:
        tend += f" ({t['end_time_ms']:.3f} ms)"
    w(f"| `{name}` | {STRESSES.get(name, '')} | {outcome(r1)} | {outcome(r2)} | "
      f"{same_bits(f'scenes/{name}-r1', f'scenes/{name}-r2')} | " + " | ".join(c) +
      f" | {tend} | {fmt(r2['seconds'] if r2 else None, '.0f')} |")
b = load("scenes/beyond-spinodal-r1")
if b:
    w(f"| `spinodal` at spacing 0.83 | lattice beyond the spinodal | {outcome(b)} | | | | | | | | | | |")
w("")
w("The error lines, as a user sees them (2 ranks; the same text on 1):")
w("")
for path in sorted(glob.glob(os.path.join(root, "scenes", "*-r2.json"))) + [os.path.join(root, "scenes", "beyond-spinodal-r1.json")]:
    r = json.load(open(path)) if os.path.exists(path) else None
    if r and r["error"]:
        name = os.path.basename(path)[:-5]
        w(f"- `{name}`: `{r['error'][:400]}`")
w("")

# ---- impact speed limit ----
w("## The highest impact speed each resolution survives")
w("")
w("`input/stress/impact-2ms.toml` (water 2.8 mm, Weber, Reynolds and Bond numbers matched, c_r 100, "
  "T 0.4, thermostat; wall 800 wide, box 1000) at drop diameters D 19.8, 39.6, 79.2 (speeds from "
  "0.2 m/s) and 158.4 (from 0.8 m/s) (h 2.5, spacing 0.8), speeds rising until the first that stops, "
  "then the midpoint; each run lasts 9 ms x 0.8/v (past the first maximum spread of the 0.8 m/s impact "
  "at D 79.2, docs/validation.md), on 2 ranks. Particles are excluded when they leave the box: in the faster "
  "D 158.4 runs the film runs off the wall's end late in the run (the impact had passed contact).")
w("")
w("| D | fluid particles | speed m/s | reduced U | outcome | max density | behind wall | excluded | t end ms |")
w("|---|---|---|---|---|---|---|---|---|")
speeds = {}
for path in glob.glob(os.path.join(root, "speed", "*.json")):
    m = re.match(r"d([\d.]+)-v([\d.]+)\.json", os.path.basename(path))
    if m:
        speeds.setdefault(float(m.group(1)), []).append((float(m.group(2)), json.load(open(path))))
limits = []
for d in sorted(speeds):
    runs = sorted(speeds[d], key=lambda x: x[0])
    stable = [v for v, r in runs if r["exit"] == 0]
    failed = [v for v, r in runs if r["exit"] != 0]
    for v, r in runs:
        n = r["n_fluid"][0] if "n_fluid" in r else "-"
        w(f"| {d} | {n} | {v} | {fmt(r.get('reduced_speed'), '.3f')} | {outcome(r)} | "
          f"{fmt(r.get('max_density'), '.4f')} | {r.get('behind_wall', '-')} | {r.get('excluded', '-')} | "
          f"{fmt(r.get('time_ms'), '.3f')} |")
    lim = max(stable) if stable else None
    first_fail = min([v for v in failed if lim is None or v > lim], default=None)
    u_lim = next((r.get("reduced_speed") for v, r in runs if v == lim), None)
    u_fail = next((r.get("reduced_speed") for v, r in runs if v == first_fail), None)
    limits.append((d, lim, u_lim, first_fail, u_fail))
w("")
w("| D | highest stable speed m/s | its reduced U | lowest failing m/s | its reduced U |")
w("|---|---|---|---|---|")
for d, lim, ul, ff, uf in limits:
    w(f"| {d} | {fmt(lim)} | {fmt(ul, '.3f')} | {fmt(ff)} | {fmt(uf, '.3f')} |")
w("")

# ---- lattice spacing ----
w("## How under-dense a lattice block may start")
w("")
w("`input/stress/spinodal.toml` (20x20 block, T 0.4, thermostat, beta viscosity, dt 0.01) at rising "
  "spacing, 3000 steps each, 1 rank. The scene check admits spacings up to 0.8231 (lattice density above "
  "the spinodal 1.4802)" + (f"; the liquid's density at T 0.4 is {LIQUID} (the runs' log)." if LIQUID else "."))
w("")
w("| spacing | density at step 0 | outcome | max density | m4 at the end |")
w("|---|---|---|---|---|")
for path in sorted(glob.glob(os.path.join(root, "spinodal", "s*.json")), key=lambda p: float(os.path.basename(p)[1:-5])):
    r = json.load(open(path))
    s = os.path.basename(path)[1:-5]
    first, last = first_last(os.path.join("spinodal", f"s{s}"))
    rho0 = f"{first['max_density']:.4f}" if first else "-"
    m4 = f"{last['shape_m4']:.3f}" if last else "-"
    w(f"| {s} | {rho0} | {outcome(r)} | {fmt(r.get('max_density'), '.4f')} | {m4} |")
w("")

# ---- hot ----
w("## T = 0.9: how large a block keeps a liquid core")
w("")
w("| run | outcome | max density at the end | spread at the end |")
w("|---|---|---|---|")
for name in ("hot/n20", "hot/n40"):
    r = load(name)
    _, last = first_last(name)
    end_rho = f"{last['max_density']:.3f}" if last else "-"
    end_spread = f"{last['spread_diameter']:.1f}" if last else "-"
    w(f"| `{name}` | {outcome(r)} | {end_rho} | {end_spread} |")
w("")

# ---- energy mode ----
w("## Energy mode: what keeps a stretched particle above T = 0")
w("")
w("| run | outcome | energy error | momentum drift |")
w("|---|---|---|---|")
for path in sorted(glob.glob(os.path.join(root, "energy", "*.json"))):
    r = json.load(open(path))
    name = os.path.basename(path)[:-5]
    w(f"| `{name}` ({r['sets']}) | {outcome(r)} | {fmt(r.get('energy_rel'), '.1e')} | {fmt(r.get('momentum_rel'), '.1e')} |")
w("")

# ---- findings, with the numbers of the runs above ----
def scene_run(name, ranks=2):
    return load(f"scenes/{name}-r{ranks}")


w("## What was found")
w("")
bounds = [(d, ul, uf, lim, ff) for d, lim, ul, ff, uf in limits if ul and uf]
if bounds:
    # U = k v / sqrt(D) (Weber matching): k from any run.
    k = next(r["reduced_speed"] * (d ** 0.5) / v for d in speeds for v, r in speeds[d] if r.get("reduced_speed"))
    falling = len(bounds) > 1 and all(b[2] <= a[2] for a, b in zip(bounds, bounds[1:]))
    # The limit in m/s (midway between the last that passed and the first that
    # stopped) against D, as a power law over the two finest drops.
    mid = [(d, 0.5 * (lim + ff)) for d, _, _, lim, ff in bounds]
    text = ("- **Impact speed.** Each resolution has a highest reduced speed U = "
            f"{k:.3f} v/sqrt(D) (v in m/s) whose first contact stays below the density stop: between " +
            ", ".join(f"{ul:.3f} and {uf:.3f} at D {d}" for d, ul, uf, _, _ in bounds) + ". ")
    if falling:
        stop = 0.99 * next((r["pole"] for d in speeds for v, r in speeds[d] if r.get("pole")), 2.0)
        gap = (f", with only {100 * (stop / LIQUID - 1):.0f} % between the liquid at {LIQUID:.2f} and the stop at {stop:.2f}"
               if LIQUID else "")
        text += ("It falls as the drop gets finer. A likely reason, not tested: the bottom of a larger drop "
                 "is flatter in particle units, so more of it meets the wall at once and the contact comes "
                 f"closer to a one-dimensional water hammer (a density jump of about rho U / c{gap}). ")
    text += ("In physical units the limit rises only slowly with size: " +
             ", ".join(f"D {d}: {lim} m/s passed, {ff} stopped" for d, _, _, lim, ff in bounds) + ". ")
    if len(mid) > 1:
        (d0, v0), (d1, v1) = mid[-2], mid[-1]
        p = __import__("math").log(v1 / v0) / __import__("math").log(d1 / d0)
        text += (f"Over the two finest drops the limit grows as D^{p:.2f}; if that held, 2 m/s would need "
                 f"D of about {d1 * (2.0 / v1) ** (1 / p):.0f} (an extrapolation far beyond the sizes run; "
                 "a 2D drop that size has millions of particles). ") if p > 0 else ""
    shipped = [(n, scene_run(n)) for n in ("impact-2ms", "impact-4ms", "impact-8ms")]
    shipped = [(n, r) for n, r in shipped if r]
    if shipped:
        text += "The shipped scenes (D 39.6): " + ", ".join(f"`{n}` {outcome(r)}" for n, r in shipped) + ". "
    runs_all = [r for d in speeds for _, r in speeds[d]]
    leaked = [r for r in runs_all if (r.get("behind_wall") or 0) > 0]
    text += ("What breaks beyond the limit: the density check stops the run at first contact (exit 3, "
             "`density ... reached 0.99/b`) with the last good state written; " +
             (f"fluid passed the wall in {len(leaked)} of {len(runs_all)} runs (column behind wall). " if leaked else
              f"in none of the {len(runs_all)} runs did fluid pass the wall: the pole is reached before the core gives way. ") +
             "A scene whose drop meets the "
             "wall faster than the measured limit for its size gets a warning before it runs "
             "(`src/setup/contact_speed_limits.csv`, written by this report).")
    w(text)
    # The table the warning uses is these runs' numbers: written here, built
    # into the binary (src/setup/contact_speed.rs). Sizes this generation did
    # not rerun keep their rows.
    w(write_contact_speed_limits([(d, round(ul, 4)) for d, ul, _, _, _ in bounds]))
sp = []
for path in glob.glob(os.path.join(root, "spinodal", "s*.json")):
    r = json.load(open(path))
    sp.append((float(os.path.basename(path)[1:-5]), r))
sp.sort(key=lambda x: x[0])
if sp:
    ok = [s_ for s_, r in sp if r["exit"] == 0]
    bad = [s_ for s_, r in sp if r["exit"] != 0]
    top = max(ok) if ok else None
    peak = next((r.get("max_density") for s_, r in sp if s_ == top), None)
    first_bad = min([b_ for b_ in bad if top is None or b_ > top], default=None)
    w(f"- **Under-dense lattice.** A 20x20 block contracts from its lattice; the fronts from its four "
      f"faces meet in the centre. Up to spacing {fmt(top)} the centre's peak density stays below the "
      f"stop ({fmt(peak, '.4f')} at {fmt(top)}), from {fmt(first_bad)} "
      f"on it reaches 0.99/b (at step {fmt(next((r.get('stop_step') for s_, r in sp if s_ == first_bad), None), 'd')}), inside the window the scene check "
      "admits (up to 0.8231). The shipped `input/formation.toml` (0.80) is close to that edge. Drops "
      "made as disks with `[relax]` start at the liquid density and do not focus. Reported as the "
      "density stop; not refused up front, because the peak depends on the block's size too (a 44x44 "
      "block at 0.80 stops, `tests/cli.rs`).")
cold = scene_run("cold")
if cold and "max_density" in cold:
    w(f"- **T = 0.25.** The block holds together (anti-clumping core), peak density "
      f"{cold['max_density']:.4f}: below the clumping temperature (docs/model.md) nothing clumps to "
      "the pole with the core on.")
h20, h40 = load("hot/n20"), load("hot/n40")
if h20 and h40:
    (_, e20), (_, e40) = first_last("hot/n20"), first_last("hot/n40")
    if e20 and e40:
        w(f"- **T = 0.9.** The densest particle at the end: {e20['max_density']:.3f} in the "
          f"{e20['n_fluid']:.0f}-particle block ({outcome(h20)}), {e40['max_density']:.3f} in the "
          f"{e40['n_fluid']:.0f}-particle block ({outcome(h40)}); table above. The attraction's range H is "
          "a large part of the small block, whose cohesion is below the bulk's.")
inv, inve = scene_run("inviscid"), scene_run("inviscid-energy")
if inv and inve:
    w(f"- **Zero viscosity.** Isothermal, two drops coalesce with no viscosity of any kind and stay "
      f"finite ({outcome(inv)}, peak density {fmt(inv.get('max_density'), '.4f')}). In energy mode the "
      f"same scene stops ({outcome(inve)}): the stretched neck cools along the steep vdW adiabat to T = 0. "
      "Before this issue such a run went on with negative temperatures until a particle reached "
      "the density pole thousands of steps later: T <= 0 is now a stop of its own.")
en = {os.path.basename(p_)[:-5]: json.load(open(p_)) for p_ in glob.glob(os.path.join(root, "energy", "*.json"))}
if en:
    w("- **Energy mode, what keeps T > 0.** " + "; ".join(
        f"`{k}` ({v['sets']}): {outcome(v)}" for k, v in sorted(en.items())) +
      ". The long-kernel density as rho* of the caloric EOS (`material.caloric_density = \"long\"`) "
      "smooths the attractive energy over H and keeps stretched particles warmer than the paper's "
      "rho* = rho; it is not the default because the paper and docs/model.md use rho.")
ad = scene_run("adaptive-2x")
if ad and "dt_first" in ad:
    w(f"- **Adaptive dt started at 2x.** The scene asks for dt {ad['dt_scene']}; the first step "
      f"already takes {ad['dt_first']:.4f} (the limit of the relaxed state), the smallest step is "
      f"{ad['dt_min']:.4f}; energy error {fmt(ad.get('energy_rel'), '.1e')}.")
e8, e8h = scene_run("eight-drops"), en.get("eight-dt0.01")
if e8 and "energy_rel" in e8:
    half = f"; with dt_max 0.01 it is {fmt(e8h.get('energy_rel'), '.1e')}" if e8h and "energy_rel" in e8h else ""
    w(f"- **Eight drops.** Momentum drift {fmt(e8.get('momentum_rel'), '.1e')} (rounding); energy "
      f"error {fmt(e8.get('energy_rel'), '.1e')} of |E0| with dt_max 0.02{half}: the integrator's "
      "error through the collision, not a missing term.")
we = scene_run("wall-edge")
if we and "excluded" in we:
    w(f"- **Wall at the domain edge.** {we['excluded']} particles of the film left the box over the "
      f"wall's end and were excluded; {we.get('behind_wall', '-')} went behind the wall; the count (fluid plus "
      f"excluded) was {'kept' if we.get('count_conserved') else '**not kept**'}.")
lg = scene_run("long")
if lg and "energy_rel" in lg:
    w(f"- **10^5 steps.** Energy error {fmt(lg.get('energy_rel'), '.1e')}, momentum drift "
      f"{fmt(lg.get('momentum_rel'), '.1e')}, peak density {fmt(lg.get('max_density'), '.4f')}.")
names = [os.path.basename(p_)[: -len("-r1.json")] for p_ in glob.glob(os.path.join(root, "scenes", "*-r1.json"))]
diff = [n for n in names if n != "beyond-spinodal" and same_bits(f"scenes/{n}-r1", f"scenes/{n}-r2") == "**no**"]
w(f"- **1 and 2 ranks** gave the same diagnostics bit for bit in every scene" +
  (f" except {', '.join(diff)}." if diff else "."))
w("")
fuzz = os.path.join(root, "fuzz.log")
if os.path.exists(fuzz):
    w("## Fuzzing (`tests/scene/fuzz.rs`, `tests/io/files.rs`)")
    w("")
    w("Property tests with fixed seeds (so these counts are the same on every run): generated valid "
      "scenes (2D and 3D, random effects, fixed or adaptive dt, with and without wall) run 50 steps "
      "in-process; mutated scenes (numbers set negative, zero, NaN, infinite, huge, wrong type or "
      "length; keys removed or added; text cut short; random bytes) must be refused or run, never "
      "panic; damaged snapshots and checkpoints (cut short, bytes flipped in data and metadata, "
      "overwritten) must be refused by `dropmpi verify` and `--restart` with one `error:` line. "
      "Outcome counts as the tests print them:")
    w("")
    w("```")
    for line in (l.lstrip(".") for l in open(fuzz).read().splitlines()):
        if re.match(r"^\s+\d+\s", line) or re.search(r"cases in|damaged files in|mutated|valid scenes", line):
            w(line.rstrip())
    w("```")
    w("")
    w("A valid generated scene that stops on `temperature` runs in energy mode (the check applies only "
      "there) from a lattice relaxed for at most 40 steps, at a random temperature and h: its surface "
      "particles can cool to T = 0 within 50 steps (see the energy-mode finding above). "
      "\"Unused bytes\" are flips that landed where HDF5 keeps no data: the file still compares equal "
      "under `h5diff`.")
    w("")
w(open(os.path.join(os.path.dirname(__file__), "fixes.md")).read().rstrip())


def previous_page():
    """The committed page (the shell's redirect has already emptied the file itself)."""
    r = subprocess.run(["git", "show", "HEAD:docs/stability.md"], capture_output=True, text=True,
                       cwd=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
    return r.stdout if r.returncode == 0 else ""


def sections(text):
    found = {}
    for block in re.split(r"\n(?=## )", text):
        if block.startswith("## "):
            title, _, body = block.partition("\n")
            found[title[3:].strip()] = body.strip("\n")
    return found


def carry_over(page, old_page):
    """Parts this generation did not run (no runs under out/stability) are carried over from
    the committed page, marked: the energy-mode section, the fuzz section, and the speed rows
    of drop sizes not rerun (the D 158.4 runs take 15-20 minutes each)."""
    old = sections(old_page)
    commit = subprocess.run(["git", "log", "-1", "--format=%h", "--", "docs/stability.md"], capture_output=True,
                            text=True).stdout.strip() or "the previous commit"
    note = f"*Carried over from the page at commit {commit}: this generation did not rerun it.*"
    new = sections(page)
    text = page
    def empty(body):
        """A section with a table but no row in it: its part was not run."""
        rows = [line for line in body.splitlines() if line.startswith("|") and not line.startswith("|---")]
        return len(rows) == 1
    for title in old:
        if not title.startswith(("Energy mode", "Fuzzing")):
            continue
        if title in new and not empty(new[title]):
            continue
        if title in new:
            text = text.replace(f"\n## {title}\n\n{new[title]}\n", "\n", 1)
        body = old[title] if old[title].startswith("*Carried over") else note + "\n\n" + old[title]
        text = text.replace("\n## What was found", f"\n## {title}\n\n{body}\n\n## What was found", 1) \
            if title.startswith("Energy") else text + f"\n\n## {title}\n\n{body}\n"
    speed = next((t for t in new if t.startswith("The highest impact speed")), None)
    if speed and speed in old:
        have = {line.split("|")[1].replace("(carried over)", "").strip() for line in new[speed].splitlines()
                if line.startswith("| ")}
        rows = [line for line in old[speed].splitlines()
                if line.startswith("| ") and re.match(r"\| [\d.]+ (\(carried over\) )?\|", line)
                and line.split("|")[1].replace("(carried over)", "").strip() not in have]
        by_table = {}
        for line in rows:
            cells = line.split("|")
            if "carried over" not in line:
                cells[1] = f" {cells[1].strip()} (carried over) "
            by_table.setdefault(len(cells), []).append("|".join(cells))
        body = new[speed]
        for width, extra in by_table.items():
            lines = body.splitlines()
            # After the table's last row (its separator when it has no row yet).
            last = max((k for k, l in enumerate(lines) if l.startswith("|") and len(l.split("|")) == width), default=None)
            if last is not None:
                lines[last + 1:last + 1] = extra
            body = "\n".join(lines)
        if rows:
            kept = re.search(r"Rows marked \(carried over\) are from the page at commit (\w+)", old[speed])
            body += (f"\n\nRows marked (carried over) are from the page at commit {kept.group(1) if kept else commit}: "
                     "this generation did not rerun those sizes.")
        text = text.replace(new[speed], body, 1)
    return text


print(carry_over("\n".join(out), previous_page()))
