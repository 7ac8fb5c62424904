"""The stress criteria of one run (docs/stability.md, scripts/stability.sh):
outcome, NaN, densest particle against 1/b, fluid behind the wall, particle
count, momentum drift without external forces, energy budget in energy mode.

    analyse.py OUTPUT_DIR EXIT_CODE LOG [--ranks N --seconds S --scene FILE --sets "..."] > OUTPUT_DIR.json
"""
import argparse
import csv
import glob
import json
import math
import os
import re
import sys
import tomllib

import h5py
import numpy as np


def diagnostics(out):
    path = os.path.join(out, "diagnostics.csv")
    if not os.path.exists(path):
        return None
    rows = list(csv.DictReader(open(path)))
    if not rows:
        return None
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0].keys()}


def snapshot_rows(path):
    with h5py.File(path, "r") as f:
        p = f["particles"]
        return p["id"][()], p["kind"][()], p["position"][()], p["density"][()], float(f.attrs["time"])


def behind_wall(scene, kind, x):
    """Fluid particles below the wall's bottom row and over its extent."""
    w = scene.get("wall")
    if w is None:
        return 0
    bottom = w["y"] - (w["rows"] - 1) * w["spacing"]
    fluid = kind == 0
    over = (x[:, 0] >= w["x"][0]) & (x[:, 0] <= w["x"][1])
    if x.shape[1] == 3 and "z" in w:
        over &= (x[:, 2] >= w["z"][0]) & (x[:, 2] <= w["z"][1])
    return int(np.sum(fluid & over & (x[:, 1] < bottom)))


def analyse(out, code, log):
    scene = tomllib.load(open(os.path.join(out, "scene.toml"), "rb")) if os.path.exists(os.path.join(out, "scene.toml")) else {}
    text = open(log).read() if os.path.exists(log) else ""
    error = next((l for l in text.splitlines() if l.startswith("error:")), "")
    panicked = "panicked" in text
    m = re.search(r"at step (\d+): particle (\d+): (\w[\w/]*) ([-\d.e]+)", error)
    r = {
        "exit": code,
        "error": error,
        "panicked": panicked,
        "stop_step": int(m.group(1)) if m else None,
        "stop_quantity": m.group(3) if m else None,
    }
    u = re.search(r"reduced U ([-\d.e+]+)", text)
    r["reduced_speed"] = float(u.group(1)) if u else None
    d = diagnostics(out)
    b = scene.get("material", {}).get("b", 0.5)
    r["pole"] = 1.0 / b
    if d is None:
        return r
    r["steps"] = int(d["step"][-1])
    r["time"] = float(d["time"][-1])
    if "time_ms" in d:
        r["time_ms"] = float(d["time_ms"][-1])
    r["nan"] = bool(any(np.any(~np.isfinite(v)) for k, v in d.items() if k not in ("spread_diameter", "apex_height", "bottom_height")))
    r["max_density"] = float(np.max(d["max_density"]))
    r["dt_first"] = float(d["dt"][0])
    r["dt_min"] = float(np.min(d["dt"]))
    r["dt_scene"] = float(scene.get("time", {}).get("dt", float("nan")))
    r["n_fluid"] = [int(d["n_fluid"][0]), int(d["n_fluid"][-1])]
    excluded = d.get("n_excluded", np.zeros_like(d["n_fluid"]))
    r["count_conserved"] = bool(np.all(d["n_fluid"] + excluded == d["n_fluid"][0] + excluded[0]))
    # Count, wall and excluded particles over every snapshot.
    leaks, counts, n_excl, ids_ok = 0, set(), 0, True
    last_time = None
    for path in sorted(glob.glob(os.path.join(out, "snapshots", "snap_*.h5"))):
        ids, kind, x, rho, last_time = snapshot_rows(path)
        if np.any(kind == 0):
            r["max_density"] = max(r["max_density"], float(np.max(rho[kind == 0])))
        counts.add(len(ids))
        ids_ok &= bool(np.array_equal(np.sort(ids), np.arange(len(ids))))
        leaks = max(leaks, behind_wall(scene, kind, x))
        n_excl = int(np.sum(kind == 2))
    # The end: the last snapshot (for a stopped run, its last good state).
    r["end_time"] = last_time
    unit = re.search(r"1 time = ([-\d.e+]+) s", text)
    r["end_time_ms"] = last_time * float(unit.group(1)) * 1e3 if unit and last_time is not None else None
    r["snapshot_rows"] = sorted(counts)
    r["ids_once"] = ids_ok
    r["behind_wall"] = leaks
    r["excluded"] = n_excl
    # Momentum: meaningful only without wall and gravity (no external force).
    free = "wall" not in scene and "gravity" not in scene
    r["free"] = free
    mom = np.stack([d[k] for k in ("momentum_x", "momentum_y", "momentum_z") if k in d], axis=1)
    mass = float(r["n_fluid"][0]) * scene.get("material", {}).get("mass", 1.0)
    # Scale: the momentum of the whole fluid at its largest r.m.s. speed.
    scale = math.sqrt(2.0 * mass * float(np.max(d["kinetic_energy"])))
    r["momentum_drift"] = float(np.max(np.linalg.norm(mom - mom[0], axis=1)))
    r["momentum_scale"] = scale
    r["momentum_rel"] = r["momentum_drift"] / scale if scale > 0 else float("nan")
    energy_mode = "thermostat" not in scene
    r["energy_mode"] = energy_mode
    # The budget: the drop's energy plus what excluded particles carried out.
    e = d["total_energy"] + d.get("excluded_energy", 0.0)
    r["energy_drift"] = float(np.max(np.abs(e - e[0])))
    r["energy_rel"] = r["energy_drift"] / abs(float(e[0]))
    r["energy_per_ke"] = r["energy_drift"] / float(np.max(d["kinetic_energy"])) if np.max(d["kinetic_energy"]) > 0 else float("nan")
    return r


if __name__ == "__main__":
    a = argparse.ArgumentParser()
    a.add_argument("out")
    a.add_argument("code", type=int)
    a.add_argument("log")
    a.add_argument("--ranks", type=int, default=0)
    a.add_argument("--seconds", type=float, default=float("nan"))
    a.add_argument("--scene", default="")
    a.add_argument("--sets", default="")
    args = a.parse_args()
    r = analyse(args.out, args.code, args.log)
    r.update(ranks=args.ranks, seconds=args.seconds, scene=args.scene, sets=args.sets)
    json.dump(r, sys.stdout, indent=1)
    print()
