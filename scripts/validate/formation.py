#!/usr/bin/env python3
"""Formation (docs/model.md; paper §3): a 20x20 block becomes a round drop.

usage: scripts/validate/formation.py ROOT   (ROOT: out/validate; scripts/validate.sh formation)

Needs numpy, h5py, matplotlib (scripts/prelude.sh makes .venv).
"""
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from common import figure_path, verdict, write_results  # noqa: E402
from droptools.diagnostics import load_diagnostics  # noqa: E402
from droptools.snapshots import fluid, read_snapshot, snapshot_paths  # noqa: E402

root = sys.argv[1]
out = f"{root}/formation"
d = load_diagnostics(out)
snaps = snapshot_paths(out)
first, last = read_snapshot(snaps[0]), read_snapshot(snaps[-1])
f = fluid(last)
x, rho = f["position"], f["density"]
c = x.mean(axis=0)
r = np.linalg.norm(x - c, axis=1)
centre = rho[r < 3.0].mean()
m4_0, m4_1 = d["shape_m4"][0], d["shape_m4"][-1]
n0, n1 = int(d["n_fluid"][0]), int(d["n_fluid"][-1])
rows = [
    dict(quantity="four-fold mode m4, start", measured=f"{m4_0:.4f}", target="0.43 (square)", verdict=verdict(abs(m4_0 - 0.43) < 0.01)),
    dict(quantity=f"four-fold mode m4 after {int(d['step'][-1])} steps", measured=f"{m4_1:.4f}", target="< 0.05", verdict=verdict(m4_1 < 0.05)),
    dict(quantity="centre density (r < 3)", measured=f"{centre:.4f}", target="1.75-1.80", verdict=verdict(1.75 <= centre <= 1.80)),
    dict(quantity="fluid particles kept", measured=f"{n1} of {n0}", target="all", verdict=verdict(n0 == n1)),
]
fig, axes = plt.subplots(1, 2, figsize=(8, 4))
for ax, s, label in zip(axes, (first, last), ("t = 0", f"t = {last['time']:.0f}")):
    p, dens = fluid(s)["position"], fluid(s)["density"]
    sc = ax.scatter(p[:, 0], p[:, 1], c=dens, s=8, cmap="viridis", vmin=1.4, vmax=1.85)
    ax.set_aspect("equal")
    ax.set_title(f"formation, {label}")
    ax.set_xlabel("x (reduced)")
    ax.set_ylabel("y (reduced)")
fig.colorbar(sc, ax=axes, label="density (reduced)")
fig.savefig(figure_path("formation.png"), dpi=110)
write_results(root, "formation", "Drop formation (paper §3)", rows,
              f"`input/formation.toml`: {n0} particles, a 20x20 block at spacing 0.8, T 0.4 (thermostat), dt 0.01, {int(d['step'][-1])} steps. "
              "m4 = |sum r^4 e^{4i theta}| / sum r^4 about the centroid (diagnostics.csv, `shape_m4`); the centre density is "
              "the mean over particles within 3 of the centroid in the last snapshot.",
              ["formation.png"])
