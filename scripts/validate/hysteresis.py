#!/usr/bin/env python3
"""Contact-angle hysteresis and sliding: the 2D sessile drop of input/sessile.toml (D 39.6,
`wall.contact_angle` 100 deg, gravity off) driven along the wall by a body force G along +x
(`gravity.incline = 90`), on each wall shape (scripts/validate.sh hysteresis; the runs are
ROOT/hysteresis/{shape}-g{G}).

Per run, from diagnostics.csv: the drop's mass M (n_fluid * material.mass), its speed in the
second half of the run (least-squares slope of com_x against time for time >= end/2), its
acceleration there (2 * the t^2 coefficient of a quadratic fit of com_x) and, as a check, the
slope of momentum_x / M. A frictionless wall gives the free acceleration G; the wall's
tangential force is the fraction 1 - a/G of M G. The smooth plane wall (`wall.shape =
"plane"`) pushes along the normal only: its drop must accelerate at G (within 2 %).

From `dropmpi analyse` (docs/analysis.md, side angles): the advancing (right, +x) and receding
(left) angles, each the mean over the snapshots with time >= end/2 (None skipped), their std
and the hysteresis theta_adv - theta_rec; the 2D Furmidge-type balance: the retention force
per unit length gamma (cos theta_rec - cos theta_adv) against the driving force M G (per unit
length in 2D). gamma: the run log's `model gamma` (its units line) when it has one, else the
Laplace gamma of the run's model variant from src/scene/surface_tension.csv.

A particle-wall drop is "pinned" when |speed| < PIN_SPEED and its displacement over the second
half is below one particle spacing (PIN_DISTANCE), else "sliding". A run whose log has no
`done:` line is skipped and listed as missing.

usage: scripts/validate/hysteresis.py ROOT     (ROOT: out/validate; scripts/validate.sh hysteresis)

Needs numpy, matplotlib (scripts/prelude.sh makes .venv) and a dropmpi binary with `analyse`
whose JSON has side_angles_deg ($DROPMPI_BIN or the repository's build).
"""
import glob
import json
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from common import REPO, analysis_of, figure_path, log_facts, scene, verdict, write_results  # noqa: E402
from droptools.diagnostics import load_diagnostics  # noqa: E402
from droptools import figures  # noqa: E402,F401  (matplotlib, Agg)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

root = sys.argv[1]
CASE = "hysteresis"
SHAPES = ("plane", "particles")
# The runs scripts/validate.sh asks for (its HYSTERESIS_G, HYSTERESIS_G_PLANE), to list the missing ones.
EXPECTED = {"particles": os.environ.get("HYSTERESIS_G", "0.00003 0.0001 0.0003").split(),
            "plane": os.environ.get("HYSTERESIS_G_PLANE", "0.00003 0.0001").split()}
LATE = 0.5  # the second half of a run: time >= LATE * its end time
PLANE_TOL = 0.02  # plane wall: |a/G - 1| <= PLANE_TOL
PIN_SPEED = 1e-3  # pinned: |speed| below this (reduced) ...
PIN_DISTANCE = 0.8  # ... and displacement over the second half below one particle spacing
GAMMA_CSV = os.path.join(REPO, "src", "scene", "surface_tension.csv")
PIPE = "\\|"  # a "|" inside a markdown table cell
GAMMA_DEFAULT = 2.30  # 2D, lucy, m 1, k T_n 0.02, T 0.4, h 2.5 (the row of surface_tension.csv)


def finished(out):
    log = f"{out}.log"
    return os.path.isfile(log) and any(l.startswith("[INFO rank 0] done:") for l in open(log))


def gamma_of(out, sc):
    """(gamma, where it came from): the log's model gamma, else the csv's row of the run's variant."""
    g = log_facts(out)["gamma"]
    if g is not None:
        return g, "the run log's model gamma"
    m = sc.get("material", {})
    noise = (sc.get("pair_noise") or {}).get("temperature", 0.0)
    want = (int(sc.get("dimension", 2)), m.get("kernel", "lucy"), float(m.get("mass", 1.0)), float(noise),
            float(m.get("temperature", 0.4)), float(m.get("h", 2.5)))
    if os.path.isfile(GAMMA_CSV):
        lines = [l.strip() for l in open(GAMMA_CSV) if l.strip() and not l.startswith("#")]
        head = lines[0].split(",") if lines else []
        for l in lines[1:]:
            r = dict(zip(head, l.split(",")))
            try:
                key = (int(r["dimension"]), r["kernel"], float(r["mass"]), float(r["noise_temperature"]),
                       float(r["temperature"]), float(r["h"]))
            except (KeyError, ValueError):
                continue
            if key[:2] == want[:2] and all(abs(a - b) < 1e-9 for a, b in zip(key[2:], want[2:])):
                return float(r["gamma"]), (f"the Laplace gamma of this model variant (d {want[0]}, {want[1]}, m {want[2]:g}, "
                                           f"k T_n {want[3]:g}, T {want[4]:g}, h {want[5]:g}) from src/scene/surface_tension.csv")
    return GAMMA_DEFAULT, (f"{GAMMA_DEFAULT} (the Laplace gamma of the variant k T_n 0.02, T 0.4, h 2.5 in "
                           "src/scene/surface_tension.csv; this run's variant has no row there)")


def mean_std(v):
    v = np.asarray(v, dtype=float)
    return (float(v.mean()), float(v.std())) if len(v) else (math.nan, math.nan)


def fmt(v, spec):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def measure(shape, name):
    out = f"{root}/{CASE}/{name}"
    sc = scene(out)
    grav = sc.get("gravity")
    notes = []
    if grav and "g" in grav:
        G = float(grav["g"])
        if abs(float(grav.get("incline", 0.0)) - 90.0) > 1e-9:
            notes.append(f"gravity.incline {grav.get('incline', 0)}, not 90")
    else:
        G = float(name.split("-g", 1)[1])
        notes.append("the scene has no [gravity]: G from the run's name")
    d = load_diagnostics(out)
    t, x = d["time"], d["com_x"]
    mass = float(sc.get("material", {}).get("mass", 1.0))
    M = float(d["n_fluid"][-1]) * mass
    end = float(t[-1])
    late = t >= LATE * end
    tl, xl = t[late], x[late]
    if len(tl) >= 3:
        tc = tl - tl.mean()
        speed = float(np.polyfit(tc, xl, 1)[0])
        acc = float(2.0 * np.polyfit(tc, xl, 2)[0])
        acc_p = float(np.polyfit(tc, d["momentum_x"][late], 1)[0]) / M if "momentum_x" in d else math.nan
        shift = float(xl[-1] - xl[0])
    else:
        speed = acc = acc_p = shift = math.nan
        notes.append(f"{len(tl)} diagnostics rows in the second half")
    gamma, gamma_from = gamma_of(out, sc)
    r = dict(shape=shape, name=name, out=out, G=G, M=M, end=end, speed=speed, acc=acc, acc_p=acc_p, shift=shift,
             ratio=acc / G if G else math.nan, friction=1.0 - acc / G if G else math.nan, gamma=gamma,
             gamma_from=gamma_from, t=t, dx=x - x[0], a_w=sc.get("wall", {}).get("a_w"),
             asked=sc.get("wall", {}).get("contact_angle"), a=sc.get("material", {}).get("a"), notes=notes,
             adv=math.nan, rec=math.nan, adv_std=math.nan, rec_std=math.nan, n_angles=0, ts=[], advs=[], recs=[],
             why=None)
    wx = sc.get("wall", {}).get("x")
    r["at_end"] = bool(wx and len(wx) == 2 and math.isfinite(shift) and x[-1] > wx[1] - 25.0)
    if r["at_end"]:
        notes.append(f"the drop's centre is at x {x[-1]:.0f}, near the wall's end {wx[1]:g}: its angles are not used "
                     "for the zero-speed extrapolation")
    if shape == "particles":
        r["state"] = ("pinned" if math.isfinite(speed) and abs(speed) < PIN_SPEED and abs(shift) < PIN_DISTANCE
                      else "sliding")
    a, err = analysis_of(out)
    if a is None:
        r["why"] = err
        return r
    end_a = a["run"].get("end_time") or max((s["time"] for s in a["snapshots"]), default=0.0)
    for s in a["snapshots"]:
        side = (s.get("main") or {}).get("side_angles_deg")
        if side is None or len(side) != 2:
            continue
        rec, adv = side  # [left, right]: receding, advancing (the body force is along +x)
        r["ts"].append(s["time"])
        r["advs"].append(math.nan if adv is None else adv)
        r["recs"].append(math.nan if rec is None else rec)
    ts, advs, recs = (np.array(r[k], dtype=float) for k in ("ts", "advs", "recs"))
    sel = (ts >= LATE * end_a) & np.isfinite(advs) & np.isfinite(recs)
    r["n_angles"] = int(sel.sum())
    r["adv"], r["adv_std"] = mean_std(advs[sel])
    r["rec"], r["rec_std"] = mean_std(recs[sel])
    if r["n_angles"] == 0:
        r["why"] = "no snapshot of the second half has both side angles"
    return r


def g_key(name):
    try:
        return float(name.split("-g", 1)[1])
    except (IndexError, ValueError):
        return math.inf


runs, missing = [], []
for shape in SHAPES:
    names = {os.path.basename(p[:-4]) for p in glob.glob(f"{root}/{CASE}/{shape}-g*.log")}
    names |= {os.path.basename(os.path.dirname(p)) for p in glob.glob(f"{root}/{CASE}/{shape}-g*/scene.toml")}
    names |= {f"{shape}-g{g}" for g in EXPECTED[shape]}
    for name in sorted(names, key=g_key):
        out = f"{root}/{CASE}/{name}"
        if not (os.path.isdir(out) and finished(out)):
            missing.append(name)
            continue
        try:
            runs.append(measure(shape, name))
        except (OSError, ValueError, KeyError) as e:
            missing.append(f"{name} ({type(e).__name__}: {e})")
runs.sort(key=lambda r: (SHAPES.index(r["shape"]), r["G"]))
for r in runs:
    r["hyst"] = r["adv"] - r["rec"]
    r["retention"] = r["gamma"] * (math.cos(math.radians(r["rec"])) - math.cos(math.radians(r["adv"])))
    r["drive"] = r["M"] * r["G"]
    r["balance"] = r["retention"] / r["drive"] if r["drive"] else math.nan

# ---- rows ----
rows = []
if not runs:
    rows.append(dict(quantity="hysteresis runs", measured="no runs", target="finished runs in ROOT/hysteresis",
                     verdict="**miss**", note=("missing: " + ", ".join(missing)) if missing else "no run directories"))
plane = [r for r in runs if r["shape"] == "plane"]
part = [r for r in runs if r["shape"] == "particles"]
for r in plane:
    ok = math.isfinite(r["ratio"]) and abs(r["ratio"] - 1.0) <= PLANE_TOL
    rows.append(dict(quantity=f"plane wall, G {r['G']:g}: acceleration / G", measured=fmt(r["ratio"], ".4f"),
                     target="1 (no tangential force)",
                     verdict=verdict(ok) + (f" ({100 * (r['ratio'] - 1):+.1f} %)" if math.isfinite(r["ratio"]) else "")))
for r in part:
    q = f"particle wall, G {r['G']:g}: advancing - receding"
    if r["n_angles"] == 0:
        rows.append(dict(quantity=q, measured="no side angles", target="informative",
                         verdict=f"**miss** ({(r['why'] or '')[-160:]})"))
        continue
    rows.append(dict(quantity=q, measured=f"{r['adv']:.1f} - {r['rec']:.1f} = {r['hyst']:.1f} deg ({r['state']})",
                     target="informative", verdict="reported"))
# Static hysteresis: the largest G that pins, the smallest that slides.
pinned = [r for r in part if r["state"] == "pinned"]
sliding = [r for r in part if r["state"] == "sliding"]
static, static_words = None, None
if part:
    if pinned and sliding:
        p, s = max(pinned, key=lambda r: r["G"]), min(sliding, key=lambda r: r["G"])
        static = (f"pinned up to G {p['G']:g} (advancing - receding {fmt(p['hyst'], '.1f')} deg, retention "
                  f"gamma (cos rec - cos adv) {fmt(p['retention'], '.3f')} against M G {p['drive']:.3f}), slides from G {s['G']:g}")
        if p["G"] > s["G"]:
            static += " (not monotonic in G: pinned above a sliding G)"
        static_words = (f"on the particle wall the drop is pinned at G {p['G']:g} and slides at G {s['G']:g}: the static "
                        f"retention force per unit length lies between M G {p['drive']:.3f} and {s['drive']:.3f}")
    elif sliding:
        fit = [r for r in sliding if math.isfinite(r["hyst"]) and math.isfinite(r["speed"]) and not r.get("at_end")]
        if len(fit) >= 2 and len({round(r["speed"], 12) for r in fit}) >= 2:
            k, h0 = np.polyfit([r["speed"] for r in fit], [r["hyst"] for r in fit], 1)
            extra = f"advancing - receding extrapolated linearly to zero speed from {len(fit)} runs: {h0:.1f} deg"
        elif fit:
            extra = f"one sliding run with angles ({fit[0]['hyst']:.1f} deg at speed {fit[0]['speed']:.2e}): no extrapolation"
        else:
            extra = "no sliding run has side angles: no extrapolation"
        # The smallest G that slides bounds the static retention: gamma (cos rec - cos adv) < M G,
        # so the static hysteresis at the asked angle is below (M G / gamma) / sin(theta).
        low = min(sliding, key=lambda r: r["G"])
        theta = math.radians(low["asked"] or 100.0)
        bound = math.degrees(low["drive"] / low["gamma"] / math.sin(theta)) if low.get("gamma") else math.nan
        extra += (f"; sliding at G {low['G']:g} bounds the static retention by M G {low['drive']:.3f}, so the static "
                  f"hysteresis is below {bound:.1f} deg at {math.degrees(theta):.0f} deg")
        static = "all runs slide: the corrugation acts as a friction, not a pinning; " + extra
        static_words = (f"on the particle wall the drop slides at every G ({', '.join(format(r['G'], 'g') for r in sliding)}): "
                        f"the corrugation acts as a friction, not a pinning ({extra})")
    else:
        p = max(pinned, key=lambda r: r["G"])
        static = (f"all runs pinned, up to G {p['G']:g} (advancing - receding {fmt(p['hyst'], '.1f')} deg): the static "
                  f"retention force per unit length is above M G {p['drive']:.3f}")
        static_words = (f"on the particle wall the drop is pinned at every G up to {p['G']:g}: the static retention force "
                        f"per unit length is above M G {p['drive']:.3f}")
    rows.append(dict(quantity="static hysteresis, particle wall", measured=static, target="informative", verdict="reported"))

# ---- text ----
seconds = sum(json.load(open(p)).get("seconds", 0.0) for p in glob.glob(f"{root}/{CASE}/*.cost.json"))
head = ("| wall | G | M | speed (2nd half) | acceleration a | a / G | momentum slope / (M G) | wall force 1 - a/G | "
        "state | advancing (deg) | receding (deg) | adv - rec (deg) | snapshots | gamma (cos rec - cos adv) | M G | "
        "retention / M G | notes |")
lines = [head, "|" + "---|" * (head.count("|") - 1)]
for r in runs:
    notes = list(r["notes"])
    if r["why"]:
        notes.append(r["why"][-160:])
    lines.append(
        f"| {r['shape']} | {r['G']:g} | {r['M']:.0f} | {fmt(r['speed'], '.3e')} | {fmt(r['acc'], '.3e')} | "
        f"{fmt(r['ratio'], '.4f')} | {fmt(r['acc_p'] / r['G'] if r['G'] else math.nan, '.4f')} | {fmt(r['friction'], '.3f')} | "
        f"{r.get('state', '-')} | {fmt(r['adv'], '.1f')} +- {fmt(r['adv_std'], '.1f')} | "
        f"{fmt(r['rec'], '.1f')} +- {fmt(r['rec_std'], '.1f')} | {fmt(r['hyst'], '.1f')} | {r['n_angles']} | "
        f"{fmt(r['retention'], '.4f')} | {r['drive']:.4f} | {fmt(r['balance'], '.2f')} | {'; '.join(notes).replace('|', PIPE) or '-'} |")
if not runs:
    lines.append("| - | - | - | - | - | - | - | - | - | - | - | - | 0 | - | - | - | no finished runs |")
gammas = sorted({(r["gamma"], r["gamma_from"]) for r in runs})
gamma_text = ("; ".join(f"gamma = {g:.2f}: {w}" for g, w in gammas) if gammas
              else f"gamma = {GAMMA_DEFAULT}: the Laplace gamma of this model variant (k T_n 0.02) from src/scene/surface_tension.csv")
first = runs[0] if runs else {}
findings = []
if plane:
    dev = max(abs(r["ratio"] - 1.0) for r in plane) if all(math.isfinite(r["ratio"]) for r in plane) else math.nan
    ratios = ", ".join(f"{fmt(r['ratio'], '.3f')} at G {r['G']:g}" for r in plane)
    if math.isfinite(dev) and dev <= PLANE_TOL:
        findings.append(f"On the smooth plane wall the drop accelerates at a / G = {ratios}: the free acceleration within "
                        f"{100 * dev:.1f} %, so the plane wall exerts no tangential force, as built.")
    else:
        findings.append(f"On the smooth plane wall the drop accelerates at a / G = {ratios}: "
                        f"{'up to ' + format(100 * dev, '.1f') + ' %' if math.isfinite(dev) else 'not measurably'} off the free "
                        "acceleration, so something exerts a tangential force on it (or the run is not what this case expects).")
if part:
    hy = ", ".join(f"{fmt(r['hyst'], '.1f')} deg at G {r['G']:g} ({r['state']}, speed {fmt(r['speed'], '.2e')}, "
                   f"wall force {fmt(r['friction'], '.2f')} of M G, retention {fmt(r['balance'], '.2f')} of M G)" for r in part)
    findings.append(static_words[0].upper() + static_words[1:] + f"; advancing - receding: {hy}.")
asked = sorted({format(r["asked"], "g") for r in runs if r["asked"] is not None})
text = (f"`input/sessile.toml` (D 39.6, `wall.contact_angle` {', '.join(asked) + ' deg' if asked else 'not in the scenes'}, resolved a_w "
        f"{', '.join(sorted({format(r['a_w'], 'g') for r in runs if r['a_w'] is not None})) or '?'} with a = {first.get('a', '?')}) "
        "driven along the wall by a body force G along +x (`gravity = {}`, `gravity.g = G`, `gravity.incline = 90`), "
        "per wall shape. Speed and acceleration: least-squares fits (linear; quadratic, a = 2 x its t^2 coefficient) of "
        f"com_x over the second half of each run; \"momentum slope\" is the slope of momentum_x / M there. Advancing "
        "(right) and receding (left) angles: `dropmpi analyse`'s side angles (docs/analysis.md), mean +- std over the "
        f"snapshots of the second half. A particle-wall drop is pinned when |speed| < {PIN_SPEED:g} and it moves less "
        f"than {PIN_DISTANCE:g} (one particle spacing) over the second half. The 2D Furmidge-type balance sets the "
        "retention force per unit length gamma (cos theta_rec - cos theta_adv) against the driving force M G (M the "
        f"drop's mass per unit length); {gamma_text}. The runs took {seconds:.0f} s ({seconds / 3600:.2f} hours) of wall-clock on 2 cores "
        "(the sum of their cost.json)."
        + (f" Missing (not finished): {', '.join(missing)}." if missing else "")
        + "\n\n" + "\n".join(lines) + ("\n\n" + " ".join(findings) if findings else ""))
summary = " ".join(findings) if findings else ("no finished runs" + (f" (missing: {', '.join(missing)})" if missing else ""))

# ---- figure ----
figs = []
if runs:
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    for i, r in enumerate(runs):
        c = f"C{i % 10}"
        ls = "--" if r["shape"] == "plane" else "-"
        label = f"{r['shape']}, G {r['G']:g}"
        ax1.plot(r["t"], r["dx"], ls, color=c, lw=1.3, label=label)
        if r["shape"] == "plane":
            tt = np.linspace(r["t"][0], r["t"][-1], 200)
            ax1.plot(tt, 0.5 * r["G"] * (tt - r["t"][0]) ** 2, ":", color=c, lw=3, alpha=0.5, zorder=1,
                     label=f"free: G t^2/2, G {r['G']:g}")
        if r["ts"]:
            ax2.plot(r["ts"], r["advs"], ls, marker="o", ms=3, color=c, lw=1, label=f"{label}: advancing (right)")
            ax2.plot(r["ts"], r["recs"], ls, marker="s", ms=3, mfc="none", color=c, lw=0.8, alpha=0.7,
                     label=f"{label}: receding (left)")
    ax1.set_xlabel("time (reduced)")
    ax1.set_ylabel("com_x - com_x(0)")
    ax1.set_title("drop's centre of mass along the wall (plane dashed, particles solid;\n"
                  "the thin vertical line: the fitted second half begins)", fontsize=9)
    ax1.legend(fontsize=7)
    ax2.set_xlabel("time (reduced)")
    ax2.set_ylabel("side angle (deg)")
    ax2.set_title("advancing (filled) and receding (open) angles, dropmpi analyse", fontsize=10)
    if any(r["ts"] for r in runs):
        ax2.legend(fontsize=6, ncol=2)
    for ax in (ax1, ax2):
        ax.axvline(LATE * max(r["end"] for r in runs), color="k", lw=0.5, ls=":")  # the second half from here
    fig.tight_layout()
    fig.savefig(figure_path("hysteresis.png"), dpi=110)
    figs = ["hysteresis.png"]
if missing:
    print(f"{CASE}: missing (not finished): {', '.join(missing)}")
write_results(root, CASE, "Contact-angle hysteresis and sliding", rows, text, figs, summary=summary)
