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
