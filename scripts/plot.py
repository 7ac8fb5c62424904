#!/usr/bin/env python3
"""Plots of one run: PNGs written into OUTPUT_DIR/plots/.

usage: scripts/plot.py OUTPUT_DIR [--snapshots K]

  energies.png     kinetic, internal, potential and total energy against time
  shape.png        spread diameter and apex height against time (mm and ms
                   when the run has [units]), with the largest density
  snapshots.png    K snapshots (default 8, evenly spaced) coloured by speed

Needs numpy, h5py and matplotlib, e.g. the .venv that scripts/validate.sh
makes:  .venv/bin/python scripts/plot.py out/impact
"""
import csv
import glob
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def load(out):
    path = os.path.join(out, "diagnostics.csv")
    rows = list(csv.DictReader(open(path)))
    if not rows:
        sys.exit(f"plot.py: {path} has no rows")
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def main():
    args = sys.argv[1:]
    if not args or args[0] in ("-h", "--help"):
        print(__doc__)
        sys.exit(0 if args else 2)
    out = args[0]
    count = int(args[args.index("--snapshots") + 1]) if "--snapshots" in args else 8
    if not os.path.isfile(os.path.join(out, "diagnostics.csv")):
        sys.exit(f"plot.py: {out}: no diagnostics.csv (not a dropmpi output directory)")
    d = load(out)
    physical = "time_ms" in d
    t = d["time_ms"] if physical else d["time"]
    tlabel = "time (ms)" if physical else "time (reduced)"
    plots = os.path.join(out, "plots")
    os.makedirs(plots, exist_ok=True)

    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    axes[0].plot(t, d["kinetic_energy"], label="kinetic")
    axes[0].set_ylabel("kinetic energy")
    for k in ("internal_energy", "potential_energy", "total_energy"):
        axes[1].plot(t, d[k] - d[k][0], label=k.replace("_", " ") + " - initial")
    axes[1].set_ylabel("change since the start")
    axes[1].set_xlabel(tlabel)
    for a in axes:
        a.legend(fontsize=8)
    fig.suptitle(f"{out}: energies")
    fig.tight_layout()
    fig.savefig(os.path.join(plots, "energies.png"), dpi=100)

    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    unit = " (mm)" if physical else ""
    suffix = "_mm" if physical else ""
    axes[0].plot(t, d["spread_diameter" + suffix])
    axes[0].set_ylabel("spread diameter" + unit)
    axes[1].plot(t, d["apex_height" + suffix])
    axes[1].set_ylabel("apex height" + unit)
    axes[2].plot(t, d["max_density"])
    axes[2].axhline(2.0, color="k", lw=0.5, ls=":")
    axes[2].set_ylabel("largest density (pole 1/b = 2)")
    axes[2].set_xlabel(tlabel)
    fig.suptitle(f"{out}: shape")
    fig.tight_layout()
    fig.savefig(os.path.join(plots, "shape.png"), dpi=100)

    files = sorted(glob.glob(os.path.join(out, "snapshots", "snap_*.h5")))
    if files:
        pick = [files[int(round(k))] for k in np.linspace(0, len(files) - 1, min(count, len(files)))]
        cols = min(4, len(pick))
        rows_n = (len(pick) + cols - 1) // cols
        fig, axes = plt.subplots(rows_n, cols, figsize=(4 * cols, 3.6 * rows_n), squeeze=False, constrained_layout=True)
        vmax = 0.0
        frames = []
        for f in pick:
            with h5py.File(f, "r") as h:
                x = h["particles/position"][:]
                v = h["particles/velocity"][:]
                kind = h["particles/kind"][:]
                scale = h.attrs["length_unit_m"] * 1e3 if "length_unit_m" in h.attrs else 1.0
                tu = h.attrs["time_unit_s"] * 1e3 if "time_unit_s" in h.attrs else None
                frames.append((x * scale, np.linalg.norm(v, axis=1), kind, h.attrs["time"], tu))
                vmax = max(vmax, float(np.linalg.norm(v[kind == 0], axis=1).max(initial=0.0)))
        # Frame the fluid (the wall may be far wider), with a margin.
        lo = np.min([fr[0][fr[2] == 0, :2].min(axis=0) for fr in frames if (fr[2] == 0).any()], axis=0)
        hi = np.max([fr[0][fr[2] == 0, :2].max(axis=0) for fr in frames if (fr[2] == 0).any()], axis=0)
        pad = 0.08 * (hi - lo).max()
        lo, hi = lo - pad, hi + pad
        for ax, (x, speed, kind, time, tu) in zip(axes.flat, frames):
            fluid = kind == 0
            sc = ax.scatter(x[fluid, 0], x[fluid, 1], c=speed[fluid], s=1, cmap="viridis", vmin=0, vmax=vmax or 1)
            ax.scatter(x[~fluid, 0], x[~fluid, 1], c="0.5", s=0.5)
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_aspect("equal")
            ax.set_title(f"t = {time * tu:.2f} ms" if tu else f"t = {time:.2f}")
        for ax in list(axes.flat)[len(frames):]:
            ax.axis("off")
        fig.colorbar(sc, ax=axes, shrink=0.6, label="speed (reduced)")
        fig.savefig(os.path.join(plots, "snapshots.png"), dpi=80)
    print(f"plot.py: wrote {plots}/energies.png, shape.png" + (", snapshots.png" if files else ""))


if __name__ == "__main__":
    main()
