#!/usr/bin/env python3
"""The wetting wall (docs/model.md, the wetting wall): the static contact angle against
the wall attraction a_w/a, and the angle `wall.contact_angle` asks for.

calibrate (scripts/validate.sh wetting): sessile drops with gravity off at each a_w/a, per
wall shape and drop size (ROOT/wetting/{shape}-d{D}-x{a_w/a}). The angle of each snapshot
is `dropmpi analyse`'s (docs/analysis.md, "Contact angle"); the angle of a run is the mean
over the snapshots of the second half of the run (the drop has spread by then; the pair
noise makes the angle fluctuate about its mean), with their standard deviation. Writes
src/scene/contact_angle.csv (the table `wall.contact_angle` interpolates; rebuild the
binary after), ROOT/wetting/results.json and the figure wetting.png, with the mean-field
estimate cos theta = c a_w/a - 1 (c 2.4 to 3.3) beside the measured angles.

angles (scripts/validate.sh angles): sessile drops with `wall.contact_angle` asked
(ROOT/angles/{shape}-d{D}-t{angle}); the measured angle (the same mean) against the asked
one, within 5 degrees. Writes ROOT/angles/results.json and the figure angles.png.

A run whose log has no `done:` line is still running (or stopped): it is skipped and
listed as missing; a run refused by the scene check (an `error:` line) is a miss.

usage: scripts/validate/wetting.py ROOT calibrate|angles    (ROOT: out/validate)

Needs numpy, h5py, matplotlib (scripts/prelude.sh makes .venv) and a dropmpi binary with
`analyse` ($DROPMPI_BIN or the repository's build).
"""
import glob
import os
import re
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from common import REPO, analysis_of, figure_path, run_cost, scene, verdict, write_results  # noqa: E402
from droptools.snapshots import FLUID, read_snapshot, snapshot_paths  # noqa: E402
from droptools import figures  # noqa: E402,F401  (matplotlib, Agg)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

TABLE = os.path.join(REPO, "src", "scene", "contact_angle.csv")
HEADER = "dimension,shape,kernel,mass,noise_temperature,temperature,h,strength,range,spacing,rows,diameter,a_w_over_a,angle"
COMMENTS = ["# The static contact angle of sessile drops (gravity off) against the wall attraction a_w/a,",
            "# by model variant and wall: written by scripts/validate/wetting.py (scripts/validate.sh wetting)."]
C_MEAN_FIELD = (2.4, 3.3)  # cos theta = c a_w/a - 1 (the issue's mean-field estimate)
SETTLED = 0.5  # the angle of a run: snapshots with time >= SETTLED * its end time
TOL = 5.0  # angles: |measured - asked| <= TOL deg
SHAPES = ("particles", "plane")
MARKERS = {("particles", 39.6): ("C0", "o"), ("particles", 79.2): ("C1", "s"),
           ("plane", 39.6): ("C2", "^"), ("plane", 79.2): ("C3", "D")}


def style(shape, d):
    return MARKERS.get((shape, d), ("C4", "v"))


def num(v):
    """A scene value as the table writes it: the shortest text that reads back the same."""
    if isinstance(v, bool):
        raise ValueError(f"not a number: {v!r}")
    return str(v) if isinstance(v, int) else repr(float(v))


def mean_field(x, c):
    """theta (deg) of cos theta = c x - 1, the cosine clipped to [-1, 1]."""
    return np.degrees(np.arccos(np.clip(c * np.asarray(x, dtype=float) - 1.0, -1.0, 1.0)))


def fit_c(points):
    """c of cos theta + 1 = c x by least squares through the origin, from the points with
    0 < x and theta > 30 deg (the mean-field relation's range); None without any."""
    p = [(x, t) for x, t in points if x > 0 and t > 30]
    if not p:
        return None, 0
    x = np.array([q[0] for q in p])
    y = np.cos(np.radians([q[1] for q in p])) + 1.0
    return float((x * y).sum() / (x * x).sum()), len(p)


def runs_of(root, case, pattern):
    """(name, match) of the run directories or logs of ROOT/case whose names match."""
    names = {os.path.basename(p[:-4]) for p in glob.glob(os.path.join(root, case, "*.log"))}
    names |= {os.path.basename(os.path.dirname(p)) for p in glob.glob(os.path.join(root, case, "*", "scene.toml"))}
    found = [(n, re.fullmatch(pattern, n)) for n in names]
    return sorted(((n, m) for n, m in found if m), key=lambda q: (q[1].group(1), float(q[1].group(2)), float(q[1].group(3))))


def log_state(out):
    """'done', ('error', the error line) or ('running', why): what the run's log says."""
    path = f"{out}.log"
    if not os.path.exists(path):
        return "running", "no log"
    lines = open(path, errors="replace").read().splitlines()
    err = next((l for l in lines if l.startswith("error:")), None)
    if err:
        return "error", err
    if any(l.startswith("[INFO rank 0] done:") for l in lines):
        return "done", None
    return "running", "the log has no `done:` line yet (still running)"


def measure(out):
    """The run's angle: dict with mean, std, n (the snapshots of its second half with an
    angle), late (the snapshots of its second half), touching (of those, in contact), end
    (end time), series (time, angle or nan, of every snapshot), last (the last snapshot's
    angle) and why (None, or why there is no mean); None and the reason when `dropmpi
    analyse` refuses the run."""
    a, err = analysis_of(out)
    if a is None:
        return None, err
    snaps = a["snapshots"]
    end = a["run"].get("end_time") or (snaps[-1]["time"] if snaps else 0.0)
    angle = lambda s: s["main"]["contact_angle_deg"] if s.get("main") and s["main"].get("contact_angle_deg") is not None else None
    late = [s for s in snaps if s["time"] >= SETTLED * end]
    vals = np.array([angle(s) for s in late if angle(s) is not None], dtype=float)
    touching = sum(1 for s in late if s.get("main") and s["main"].get("touching"))
    series = (np.array([s["time"] for s in snaps]), np.array([np.nan if angle(s) is None else angle(s) for s in snaps]))
    why = None
    if not len(vals):
        why = ("the drop is not in contact with the wall in the second half (it does not wet: about 180 deg)"
               if touching == 0 else
               f"in contact in {touching} of {len(late)} late snapshots but no circle fit (complete wetting?)")
    return dict(mean=float(vals.mean()) if len(vals) else None,
                std=float(vals.std(ddof=1)) if len(vals) > 1 else 0.0 if len(vals) else None,
                n=len(vals), late=len(late), touching=touching, end=end, series=series,
                last=angle(snaps[-1]) if snaps else None, why=why), None


def seconds_of(out):
    try:
        return run_cost(out)["seconds"]
    except (OSError, ValueError):
        return None


def table_comments():
    """The leading `#` lines of the existing table (kept as they are)."""
    if not os.path.exists(TABLE):
        return COMMENTS
    lead = []
    for line in open(TABLE).read().splitlines():
        if not line.startswith("#"):
            break
        lead.append(line)
    return lead or COMMENTS


def variant_row(sc, x, angle):
    """The table row (14 fields) of a run's resolved scene, a_w/a x and its angle."""
    m, w = sc.get("material", {}), sc.get("wall", {})
    noise = sc["pair_noise"].get("temperature", 0.0) if "pair_noise" in sc else 0.0
    temperature = (sc.get("thermostat") or {}).get("temperature", m["temperature"])
    fields = [str(int(sc.get("dimension", 2))), w.get("shape", "particles"), m.get("kernel", "lucy"),
              num(m.get("mass", 1.0)), num(noise), num(temperature), num(m["h"]), num(w["strength"]),
              num(w["range"]), num(w["spacing"]), str(int(w["rows"])), num(sc["drop"][0]["diameter"]),
              f"{x:.6g}", f"{angle:.2f}"]
    assert len(fields) == 14 and 0 <= angle <= 180 and x >= 0, fields
    return ",".join(fields)


def minutes(runs):
    s = [r["seconds"] for r in runs if r.get("seconds") is not None]
    return sum(s) / 60.0, len(s)


def fmt(v, spec=".1f", none="-"):
    return none if v is None else format(v, spec)


# ---- calibrate ----

def calibrate(root):
    found, missing = [], []
    for name, m in runs_of(root, "wetting", r"(particles|plane)-d([0-9.]+)-x([0-9.]+)"):
        out = os.path.join(root, "wetting", name)
        state, why = log_state(out)
        if state != "done":
            missing.append((name, why if state == "running" else "stopped: " + why))
            continue
        sc = scene(out)
        w, mat = sc.get("wall", {}), sc.get("material", {})
        r = dict(name=name, out=out, shape=w.get("shape", m.group(1)), d=float(sc["drop"][0]["diameter"]),
                 x=float(w.get("a_w", 0.0)) / float(mat.get("a", 2.0)), scene=sc, seconds=seconds_of(out))
        got, err = measure(out)
        if got is None:
            r.update(mean=None, std=None, n=0, why="analysis refused: " + err[-160:], series=None, end=None)
        else:
            r.update(got)
        found.append(r)
    found.sort(key=lambda r: (r["shape"], r["d"], r["x"]))
    with_angle = [r for r in found if r["mean"] is not None]

    # The calibration table. A wall without attraction whose drop is not in contact at
    # all in the second half has the Young angle 180 deg (the drop only touches and drifts
    # off at Bo 0): that row anchors the table's obtuse end.
    anchors = [r for r in found if r["mean"] is None and r["x"] == 0.0 and r.get("late") and r.get("touching") == 0]
    # A group (wall, size) without its own a_w = 0 run gets the same limit, as the
    # physics of a wall that only repels, not as a measurement (the text says which).
    for key in sorted({(r["shape"], r["d"]) for r in with_angle}):
        if not any((a["shape"], a["d"]) == key and a["x"] == 0.0 for a in anchors + with_angle):
            model = next(r for r in with_angle if (r["shape"], r["d"]) == key)
            anchors.append(dict(model, x=0.0, mean=None, assumed=True))
    table_rows = sorted(with_angle + anchors, key=lambda r: (r["shape"], r["d"], r["x"]))
    if with_angle:
        lines = table_comments() + [HEADER] + [variant_row(r["scene"], r["x"], 180.0 if r["mean"] is None else r["mean"])
                                               for r in table_rows]
        open(TABLE, "w").write("\n".join(lines) + "\n")
        wrote = (f"`src/scene/contact_angle.csv`: {len(table_rows)} rows ({len(anchors)} of them a_w = 0 runs without "
                 "contact, written as 180 deg; rebuild the binary to use them)")
    else:
        wrote = "`src/scene/contact_angle.csv` left as it was (no run with an angle)"
    print(f"wetting: {wrote}")

    # Per wall and size: the calibrated range and the fitted mean-field c.
    rows, summary, fits = [], [], []
    groups = sorted({(r["shape"], r["d"]) for r in found})
    for shape, d in groups:
        g = [r for r in found if (r["shape"], r["d"]) == (shape, d)]
        ga = [r for r in g if r["mean"] is not None]
        q = f"calibrated angles, {shape} wall, D {d:g}"
        if not ga:
            rows.append(dict(quantity=q, measured="no angle", target="170 to 90 deg reachable", verdict="**miss**",
                             note=f"{len(g)} runs, none with an angle"))
            continue
        hi, lo = max(r["mean"] for r in ga), min(r["mean"] for r in ga)
        xs = [r["x"] for r in ga]
        c, nc = fit_c([(r["x"], r["mean"]) for r in ga])
        fits.append(f"{shape} wall, D {d:g}: c = {fmt(c, '.2f')} from {nc} points")
        # The table's range includes the 180 deg row of a_w = 0 (the interpolation reaches
        # up to it), so the obtuse end is what the resolution can reach.
        anchored = any((a["shape"], a["d"]) == (shape, d) for a in anchors)
        reach_hi = 180.0 if anchored else hi
        reference = sorted((r["x"], r["mean"]) for r in with_angle if (r["shape"], r["d"]) == (shape, 39.6))
        if d != 39.6 and len(ga) < 4 and len(reference) >= 2:
            # A few runs at another size: a check of the size dependence against D 39.6 at equal a_w/a.
            diffs = [(r["mean"] - float(np.interp(r["x"], *zip(*reference))), r["x"]) for r in ga]
            worst, xw = max(diffs, key=lambda p: abs(p[0]))
            rows.append(dict(quantity=f"size check, {shape} wall, D {d:g} against D 39.6 at equal a_w/a",
                             measured=", ".join(f"a_w/a {x:g}: {dv:+.1f} deg" for dv, x in diffs),
                             target="within 5 deg", verdict=verdict(abs(worst) <= 5) + f" (largest {worst:+.1f} deg)",
                             note=f"{len(ga)} runs; the table resolves angles in {lo:.1f}-{reach_hi:.1f} deg from these rows"))
        else:
            ok = reach_hi >= 170 and lo <= 90
            rows.append(dict(quantity=q, measured=f"angles {hi:.0f}-{lo:.0f} deg for a_w/a {min(xs):g}-{max(xs):g}"
                             + (" (and 180 at a_w 0)" if anchored else ""),
                             target="170 to 90 deg reachable",
                             verdict=verdict(ok) + ("" if ok else f" (reachable {lo:.1f}-{reach_hi:.1f} deg)"),
                             note=f"{len(ga)} of {len(g)} runs with an angle; mean-field c {fmt(c, '.2f')}"))
        summary.append(f"{shape} wall D {d:g}: {hi:.1f}-{lo:.1f} deg over a_w/a {min(xs):g}-{max(xs):g}"
                       + (f", mean-field c {c:.2f}" if c is not None else ""))
    # Plane against particles at D 39.6, at equal a_w/a.
    by = {(r["shape"], round(r["x"], 9)): r for r in with_angle if abs(r["d"] - 39.6) < 1e-9}
    pairs = sorted(x for s, x in by if s == "particles" and ("plane", x) in by)
    if pairs:
        diffs = [(by[("plane", x)]["mean"] - by[("particles", x)]["mean"], x) for x in pairs]
        dmax, xmax = max(diffs, key=lambda p: abs(p[0]))
        rows.append(dict(quantity="plane against particle wall, D 39.6, equal a_w/a",
                         measured=f"largest |difference| {abs(dmax):.1f} deg (plane {dmax:+.1f} at a_w/a {xmax:g}; {len(pairs)} pairs)",
                         target="below 5 deg (informative)", verdict=verdict(abs(dmax) < 5.0)))
        summary.append(f"plane minus particles at D 39.6: at most {abs(dmax):.1f} deg ({dmax:+.1f} at a_w/a {xmax:g})")
    elif any(r["shape"] == "plane" for r in found):
        rows.append(dict(quantity="plane against particle wall, D 39.6, equal a_w/a", measured="no pair with angles",
                         target="below 5 deg (informative)", verdict="**miss**"))
    if not found:
        rows.append(dict(quantity="wetting runs", measured="no runs", target="finished runs in ROOT/wetting",
                         verdict="**miss**", note=f"{len(missing)} unfinished"))

    # The text.
    lo_c, hi_c = C_MEAN_FIELD
    tab = ["| wall | D | a_w/a | angle (deg, mean) | std (deg) | snapshots | mean-field estimate (deg, c "
           f"{hi_c}-{lo_c}) |", "|---|---|---|---|---|---|---|"]
    for r in found:
        est = f"{mean_field(r['x'], hi_c):.0f}-{mean_field(r['x'], lo_c):.0f}"
        if r["mean"] is None:
            tab.append(f"| {r['shape']} | {r['d']:g} | {r['x']:g} | no angle: {r['why']} | - | 0 | {est} |")
        else:
            tab.append(f"| {r['shape']} | {r['d']:g} | {r['x']:g} | {r['mean']:.1f} | {r['std']:.1f} | "
                       f"{r['n']} of {r['late']} | {est} |")
    mins, ncost = minutes(found)
    parts = [
        "Sessile drops with gravity off (`input/validate/wetting.toml`: the impact's liquid with pair noise, "
        "the wall core c_r 30, range 1) set on the wall at each wall attraction a_w/a; the angle of each snapshot from "
        "`dropmpi analyse` (docs/analysis.md, \"Contact angle\"), the angle of a run the mean over the snapshots with "
        f"time >= {SETTLED:g} of its end time (std: their standard deviation; the noise makes the angle fluctuate). "
        f"The mean-field estimate: cos theta = c a_w/a - 1 with c {lo_c}-{hi_c}.",
        "\n".join(tab),
        "Mean-field c fitted to the measured angles (cos theta + 1 = c a_w/a through the origin, points with "
        "a_w/a > 0 and theta > 30 deg): " + ("; ".join(fits) if fits else "no points") + ".",
        f"Written: {wrote}. Runs left out of the table (no angle): "
        + ("; ".join(f"{r['name']} ({r['why']})" for r in found if r["mean"] is None) or "none") + ".",
        "The table's a_w = 0 rows are 180 deg, the Young angle of a wall without attraction: measured "
        "(no contact in the second half) for " + (", ".join(f"{a['shape']} D {a['d']:g}" for a in anchors if not a.get("assumed")) or "none")
        + "; taken as that limit, without a run, for " + (", ".join(f"{a['shape']} D {a['d']:g}" for a in anchors if a.get("assumed")) or "none") + ".",
        "Missing (not finished, skipped): " + ("; ".join(f"{n} ({w})" for n, w in missing) or "none") + ".",
        f"Run time of the study: {mins:.1f} min (the wall-clock of {ncost} finished runs, 2 ranks each).",
    ]
    text = "\n\n".join(parts)

    # The figure: angle against a_w/a; angle against time of the D 39.6 particle runs.
    fig, (ax, ax_t) = plt.subplots(1, 2, figsize=(13.5, 4.8), gridspec_kw=dict(width_ratios=[1, 1.05]))
    xmax = max([r["x"] for r in found] + [0.25]) * 1.08
    xx = np.linspace(0.0, xmax, 200)
    ax.fill_between(xx, mean_field(xx, hi_c), mean_field(xx, lo_c), color="0.85",
                    label=f"mean field, cos theta = c a_w/a - 1, c {lo_c}-{hi_c}")
    for shape, d in groups:
        col, mk = style(shape, d)
        ga = [r for r in found if (r["shape"], r["d"]) == (shape, d) and r["mean"] is not None]
        gn = [r for r in found if (r["shape"], r["d"]) == (shape, d) and r["mean"] is None]
        if ga:
            ax.errorbar([r["x"] for r in ga], [r["mean"] for r in ga], yerr=[r["std"] for r in ga], color=col,
                        marker=mk, ms=5, lw=1, capsize=3, label=f"{shape} wall, D {d:g}")
        if gn:  # no angle: not in contact (drawn at 180) or no fit (drawn at 0)
            ax.plot([r["x"] for r in gn], [180.0 if r.get("touching", 1) == 0 else 0.0 for r in gn], color=col,
                    marker=mk, ms=6, ls="none", mfc="none")
    if any(r["mean"] is None for r in found):
        ax.plot([], [], "k", marker="o", ls="none", mfc="none", label="no angle (180: no contact; 0: no fit)")
    for y in (90, 170):
        ax.axhline(y, color="k", lw=0.5, ls=":")
    ax.set_xlim(-0.01, xmax)
    ax.set_ylim(-5, 185)
    ax.set_xlabel("wall attraction a_w / a")
    ax.set_ylabel("static contact angle (deg)")
    ax.set_title(f"mean over t >= {SETTLED:g} t_end, error bars: std over the snapshots", fontsize=10)
    ax.legend(fontsize=7, loc="lower left")
    ts = [r for r in found if r["shape"] == "particles" and abs(r["d"] - 39.6) < 1e-9 and r.get("series") is not None]
    cmap = plt.get_cmap("viridis")
    xs_t = sorted({r["x"] for r in ts})
    for r in ts:
        t, th = r["series"]
        k = xs_t.index(r["x"]) / max(1, len(xs_t) - 1)
        ax_t.plot(t, th, "-", marker=".", ms=3, lw=1, color=cmap(0.9 * k),
                  label=f"a_w/a {r['x']:g}" + (" (no angle)" if r["mean"] is None else ""))
    if ts:
        ax_t.axvline(SETTLED * max(r["end"] for r in ts), color="k", lw=0.8, ls="--", label=f"{SETTLED:g} t_end")
        ax_t.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    else:
        ax_t.text(0.5, 0.5, "no finished particle-wall run at D 39.6", ha="center", transform=ax_t.transAxes)
    ax_t.set_ylim(-5, 185)
    ax_t.set_xlabel("time (reduced)")
    ax_t.set_ylabel("contact angle (deg)")
    ax_t.set_title("particle wall, D 39.6: the angle settling", fontsize=10)
    fig.tight_layout()
    fig.savefig(figure_path("wetting.png"), dpi=110)
    plt.close(fig)
    write_results(root, "wetting", "Wetting wall: contact angle against the wall attraction", rows, text, ["wetting.png"],
                  summary="; ".join(summary))
    for r in found:
        print(f"wetting: {r['name']}: a_w/a {r['x']:g}: " + (f"{r['mean']:.2f} +- {r['std']:.2f} deg ({r['n']} snapshots)"
                                                             if r["mean"] is not None else f"no angle ({r['why']})"))
    for n, w in missing:
        print(f"wetting: {n}: missing ({w})")


# ---- angles ----

def log_a_w(out):
    m = re.search(r"attraction a_w = ([-0-9.eE+]+)", open(f"{out}.log", errors="replace").read())
    return float(m.group(1)) if m else None


def draw_cap(ax, r):
    """The last snapshot's fluid particles of run r, with the tangents of its angle."""
    path = snapshot_paths(r["out"])[-1]
    snap = read_snapshot(path, ("kind", "position"))
    x = snap["position"][snap["kind"] == FLUID]
    ax.scatter(x[:, 0], x[:, 1], s=0.3, c="C0", rasterized=True)
    ax.axhline(0.0, color="k", lw=0.8)
    y0 = x[:, 1].min()
    height = x[:, 1].max() - y0
    theta = r.get("last")
    if theta is not None:
        foot = x[x[:, 1] < y0 + 1.0]
        th = np.radians(theta)
        for x_end, sign in ((foot[:, 0].min(), 1), (foot[:, 0].max(), -1)):
            L = 0.4 * max(height, 10.0)
            ax.plot([x_end, x_end + sign * L * np.cos(th)], [y0, y0 + L * np.sin(th)], "C3-", lw=1)
    ax.set_aspect("equal")
    c = 0.5 * (x[:, 0].min() + x[:, 0].max())
    half = 0.5 * (x[:, 0].max() - x[:, 0].min()) + 4
    ax.set_xlim(c - half, c + half)
    ax.set_ylim(-3, max(height, 10.0) + 5)
    ax.set_title(f"{r['shape']} wall, D {r['d']:g}, asked {r['asked']:g}:\nmean {fmt(r['mean'])} deg; "
                 f"last snapshot (t {snap['time']:.0f}) {fmt(theta)}", fontsize=8)
    ax.tick_params(labelsize=6)


def angles(root):
    found, missing = [], []
    rows = []
    for name, m in runs_of(root, "angles", r"(particles|plane)-d([0-9.]+)-t([0-9.]+)"):
        out = os.path.join(root, "angles", name)
        state, why = log_state(out)
        sc = scene(out)
        w, mat = sc.get("wall", {}), sc.get("material", {})
        r = dict(name=name, out=out, shape=w.get("shape", m.group(1)),
                 d=float(sc["drop"][0]["diameter"]) if sc.get("drop") else float(m.group(2)),
                 asked=float(w.get("contact_angle", m.group(3))), seconds=seconds_of(out))
        q = f"static angle {r['asked']:g} deg, {r['shape']} wall, D {r['d']:g}"
        if state == "running":
            missing.append((name, why))
            continue
        if state == "error":
            r.update(mean=None, why=why)
            found.append(r)
            rows.append(dict(quantity=q, measured="refused" if "contact_angle" in why else "stopped",
                             target=f"{r['asked']:g} +-{TOL:g} deg", verdict=f"**miss** ({why[:300]})"))
            continue
        a_w = w.get("a_w", log_a_w(out))
        r["x"] = None if a_w is None else float(a_w) / float(mat.get("a", 2.0))
        got, err = measure(out)
        if got is None:
            r.update(mean=None, why="analysis refused: " + err[-160:])
        else:
            r.update(got)
        found.append(r)
        if r["mean"] is None:
            rows.append(dict(quantity=q, measured="no angle", target=f"{r['asked']:g} +-{TOL:g} deg",
                             verdict=f"**miss** ({r['why'][:160]})"))
        else:
            diff = r["mean"] - r["asked"]
            rows.append(dict(quantity=q, measured=f"{r['mean']:.1f} deg", target=f"{r['asked']:g} +-{TOL:g} deg",
                             verdict=verdict(abs(diff) <= TOL) + f" ({diff:+.1f} deg)",
                             note=f"a_w/a {fmt(r['x'], '.4f')}, std {r['std']:.1f} deg over {r['n']} snapshots"))
    if not found:
        rows.append(dict(quantity="angles runs", measured="no runs", target="finished runs in ROOT/angles",
                         verdict="**miss**", note=f"{len(missing)} unfinished"))
    found.sort(key=lambda r: (r["shape"], r["d"], r["asked"]))

    tab = ["| wall | D | asked (deg) | a_w/a resolved | measured (deg, mean) | std (deg) | snapshots | difference (deg) |",
           "|---|---|---|---|---|---|---|---|"]
    for r in found:
        if r["mean"] is None:
            tab.append(f"| {r['shape']} | {r['d']:g} | {r['asked']:g} | {fmt(r.get('x'), '.4f')} | {r['why'][:200]} | - | 0 | - |")
        else:
            tab.append(f"| {r['shape']} | {r['d']:g} | {r['asked']:g} | {fmt(r['x'], '.4f')} | {r['mean']:.1f} | "
                       f"{r['std']:.1f} | {r['n']} of {r['late']} | {r['mean'] - r['asked']:+.1f} |")
    mins, ncost = minutes(found)
    ok = [r for r in found if r["mean"] is not None]
    text = "\n\n".join([
        "`input/sessile.toml` with `wall.contact_angle` asked (the binary resolves a_w from "
        "`src/scene/contact_angle.csv`, the wetting case's calibration), at " + ", ".join(
            f"D {d:g} (to t {e:g})" for d, e in sorted({(r["d"], r["end"]) for r in found if r.get("end")})) + ". "
        "The angle of each snapshot from `dropmpi analyse` (docs/analysis.md, \"Contact angle\"); the measured angle the "
        f"mean over the snapshots with time >= {SETTLED:g} of the end time. Target: within {TOL:g} deg of the asked angle.",
        "\n".join(tab),
        "Missing (not finished, skipped): " + ("; ".join(f"{n} ({w})" for n, w in missing) or "none") + ".",
        f"Run time of the study: {mins:.1f} min (the wall-clock of {ncost} runs, 2 ranks each).",
    ])
    summary = "; ".join(f"{r['shape']} D {r['d']:g} asked {r['asked']:g}: {r['mean']:.1f} deg" for r in ok)

    # The figure: measured against asked; the caps of the D 79.2 particle-wall runs.
    caps = [r for r in found if r["shape"] == "particles" and abs(r["d"] - 79.2) < 1e-9 and r["mean"] is not None
            and snapshot_paths(r["out"])]
    ncap = max(1, len(caps))
    fig = plt.figure(figsize=(max(10, 2.6 * ncap), 8))
    gs = fig.add_gridspec(2, ncap, height_ratios=[1.6, 1])
    ax = fig.add_subplot(gs[0, :])
    tt = np.array([80.0, 180.0])
    ax.fill_between(tt, tt - TOL, tt + TOL, color="0.85", label=f"asked +-{TOL:g} deg")
    ax.plot(tt, tt, "k-", lw=0.8, label="measured = asked")
    for shape, d in sorted({(r["shape"], r["d"]) for r in ok}):
        col, mk = style(shape, d)
        g = [r for r in ok if (r["shape"], r["d"]) == (shape, d)]
        off = {"particles": -0.8, "plane": 0.8}.get(shape, 0) + (0.4 if d > 50 else -0.4)  # spread the markers
        ax.errorbar([r["asked"] + off for r in g], [r["mean"] for r in g], yerr=[r["std"] for r in g], color=col,
                    marker=mk, ms=5, ls="none", capsize=3, label=f"{shape} wall, D {d:g}")
    ax.set_xlim(*tt)
    ax.set_ylim(*tt)
    ax.set_xlabel("asked contact angle, wall.contact_angle (deg)")
    ax.set_ylabel("measured contact angle (deg)")
    ax.set_title(f"mean over t >= {SETTLED:g} t_end; error bars: std over the snapshots", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    if not ok:
        ax.text(0.5, 0.5, "no finished run", ha="center", transform=ax.transAxes)
    if caps:
        share = None
        for k, r in enumerate(caps):
            a2 = fig.add_subplot(gs[1, k], sharey=share)
            share = share or a2
            draw_cap(a2, r)
    else:
        a2 = fig.add_subplot(gs[1, 0])
        a2.axis("off")
        a2.text(0.0, 0.5, "no finished particle-wall run at D 79.2 (the caps)", transform=a2.transAxes)
    fig.tight_layout()
    fig.savefig(figure_path("angles.png"), dpi=110)
    plt.close(fig)
    write_results(root, "angles", "Wetting wall: the asked contact angle", rows, text, ["angles.png"], summary=summary)
    for n, w in missing:
        print(f"angles: {n}: missing ({w})")


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[2] not in ("calibrate", "angles"):
        sys.exit(__doc__)
    (calibrate if sys.argv[2] == "calibrate" else angles)(sys.argv[1])
