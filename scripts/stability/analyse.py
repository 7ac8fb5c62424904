#!/usr/bin/env python3
"""The stress criteria of one run (docs/stability.md, scripts/stability.sh).

    scripts/stability/analyse.py OUTPUT_DIR EXIT_CODE LOG [--ranks N --seconds S --scene FILE --sets "..."] > OUTPUT_DIR.json

Every criterion is `dropmpi analyse`'s (docs/analysis.md): from its `checks` (over every
snapshot) fluid behind the wall, every id once, constant rows, the densest particle
against the pole 1/b, finite values; from its `budget` (diagnostics.csv) the particle
count (fluid plus excluded), the momentum drift without external forces and the energy
budget in energy mode. Here only what the binary does not do: the outcome (exit code,
error line, panic, reduced speed, from the log) and the time steps (diagnostics.csv).

Needs numpy (scripts/prelude.sh makes .venv) and a dropmpi binary with `analyse`.
"""
import argparse
import json
import os
import re
import sys
import tomllib

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from droptools.analysis import AnalysisError, analyse as run_analysis, densest  # noqa: E402
from droptools.diagnostics import load_diagnostics  # noqa: E402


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
    d = load_diagnostics(out, required=False) if os.path.isdir(out) else None
    if d is None:
        return r  # refused before it ran: no output to analyse
    try:
        a = run_analysis(out)
    except AnalysisError as e:
        r["analysis_error"] = str(e)
        return r
    # The run checks over every snapshot (a stopped run's last snapshot is its last good state).
    ch, last = a["checks"], a["snapshots"][-1]
    r.update(pole=ch["pole"], max_density=ch["max_density"], behind_wall=ch["behind_wall_max"], ids_once=ch["ids_once"],
             rows_constant=ch["rows_constant"], nan=not ch["finite"], excluded=last["n_excluded"],
             end_time=a["run"]["end_time"], end_time_ms=a["run"]["end_ms"], snapshots=a["run"]["snapshots"])
    # The budgets over every diagnostics row.
    b = a.get("budget")
    if b is not None:
        # The densest particle of the snapshots and of the diagnostics rows (between snapshots).
        r.update(nan=r["nan"] or not b["finite"], max_density=densest(a),
                 count_conserved=b["count_conserved"],
                 free=b["free"], momentum_drift=b["momentum_drift"], momentum_scale=b["momentum_scale"],
                 momentum_rel=b["momentum_rel"], energy_mode=b["energy_mode"], energy_rel=b["energy_rel"],
                 energy_per_ke=b["energy_per_ke"])
    # The time steps and counts, from diagnostics.csv.
    r["steps"] = int(d["step"][-1])
    r["time"] = float(d["time"][-1])
    if "time_ms" in d:
        r["time_ms"] = float(d["time_ms"][-1])
    r["dt_first"] = float(d["dt"][0])
    r["dt_min"] = float(np.min(d["dt"]))
    r["dt_scene"] = float(scene.get("time", {}).get("dt", float("nan")))
    r["n_fluid"] = [int(d["n_fluid"][0]), int(d["n_fluid"][-1])]
    return r


if __name__ == "__main__":
    a = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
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
