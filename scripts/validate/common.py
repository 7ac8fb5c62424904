"""Shared helpers of the validation analyses (scripts/validate/*.py)."""
import csv
import glob
import json
import os

import h5py
import numpy as np

FIGURES = "docs/figures/validation"


def load_csv(out):
    rows = list(csv.DictReader(open(os.path.join(out, "diagnostics.csv"))))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0].keys()}


def snapshots(out):
    """Snapshot paths of a run, in step order."""
    return sorted(glob.glob(os.path.join(out, "snapshots", "snap_*.h5")))


def read_snapshot(path):
    with h5py.File(path, "r") as f:
        p = f["particles"]
        d = {k: p[k][()] for k in p.keys()}
        d["time"] = float(f.attrs["time"])
        d["step"] = int(f.attrs["step"])
    return d


def fluid(snap):
    """Positions, densities and pressures of the fluid particles."""
    keep = snap["kind"] == 0
    return snap["position"][keep], snap["density"][keep], snap["pressure"][keep]


def verdict(ok):
    return "pass" if ok else "**miss**"


def write_results(root, case, title, rows, text="", figures=()):
    """rows: dicts with quantity, measured, target, verdict (and optional note)."""
    path = os.path.join(root, case, "results.json")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    json.dump({"case": case, "title": title, "rows": rows, "text": text, "figures": list(figures)},
              open(path, "w"), indent=1)
    for r in rows:
        print(f"{case}: {r['quantity']}: {r['measured']} (target {r['target']}) {r['verdict']}")


def figure_path(name):
    os.makedirs(FIGURES, exist_ok=True)
    return os.path.join(FIGURES, name)


def centre_radius(x, rho):
    """Centroid distances r, and the radius R of a disk of the drop's area at
    its centre density: R = sqrt(N m / (pi rho_c)), rho_c the mean density
    within R/2 (three fixed-point passes, m = 1). Returns (r, R, rho_c)."""
    c = x.mean(axis=0)
    r = np.linalg.norm(x - c, axis=1)
    radius = 0.5 * r.max()
    for _ in range(3):
        rho_c = rho[r < 0.5 * radius].mean()
        radius = np.sqrt(len(x) / (np.pi * rho_c))
    return r, radius, rho_c


def ke_maxima(t, ke, window=15.0, prominence=1.2, after=5.0):
    """Times of the kinetic-energy maxima of an oscillating drop: samples that
    are the largest within +-window time units and at least `prominence`
    times the smallest KE within that window (a ratio, since the oscillation
    decays by orders of magnitude), so the wiggles between maxima and the
    jitter of the decayed drop do not count. Works for uneven sampling
    (adaptive dt); a maximum needs a full window after it within the run."""
    found = []
    eps = 1e-9 * max(1.0, abs(t[-1]))
    for k in range(1, len(t) - 1):
        if t[k] <= after or t[k] + window > t[-1] + eps:
            continue
        lo = np.searchsorted(t, t[k] - window - eps, "left")
        hi = np.searchsorted(t, t[k] + window + eps, "right")
        seg = ke[lo:hi]
        if ke[k] == seg.max() and ke[k] >= prominence * seg.min():
            found.append(float(t[k]))
    return found


def run_cost(out):
    """Time-loop seconds, simulated end time, fluid particles and error line
    of a run (its log), plus the job's wall-clock and ranks (validate.sh)."""
    import re
    text = open(f"{out}.log").read()
    done = re.search(r"done: (\d+) steps to t = ([0-9.eE+-]+) in ([0-9.]+) s", text)
    fluid = re.search(r"\((\d+) fluid\)", text)
    err = next((l for l in text.splitlines() if l.startswith("error:")), None)
    cost = json.load(open(f"{out}.cost.json")) if os.path.exists(f"{out}.cost.json") else {}
    return dict(steps=int(done.group(1)) if done else None, end=float(done.group(2)) if done else None,
                loop_seconds=float(done.group(3)) if done else None, fluid=int(fluid.group(1)) if fluid else None,
                log_error=err, seconds=cost.get("seconds"), ranks=cost.get("ranks", 2))
