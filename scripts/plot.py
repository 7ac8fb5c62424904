#!/usr/bin/env python3
"""Plots of one run: PNGs written into OUTPUT_DIR/plots/.

usage: scripts/plot.py OUTPUT_DIR [--snapshots K] [--analysis]

  energies.png     kinetic, internal, potential and total energy against time
  shape.png        spread diameter and apex height against time (mm and ms
                   when the run has [units]), with the largest density
  snapshots.png    K snapshots (default 8, evenly spaced) coloured by speed
  with --analysis, from `dropmpi analyse` (docs/analysis.md; cached in
  OUTPUT_DIR/analysis.json):
  sequence.png     the impact's stages (first contact, maximum spread, recoil,
                   lift-off, apex, second contact, second spread, end),
                   coloured by cluster (paper Fig. 10)
  spread-apex.png  the main drop's spread and heights against time after first
                   contact, the paper's 8.4 and 29.4 ms marked (paper Fig. 13)
  fragments.png    fragments and lone particles against time
  psi6.png         hexagonal order |psi6| of the last snapshot

Needs numpy, h5py and matplotlib (scripts/prelude.sh makes .venv), and for
--analysis a dropmpi binary with `analyse` ($DROPMPI_BIN, target/release/dropmpi
or PATH):  .venv/bin/python scripts/plot.py out/impact --analysis
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from droptools.diagnostics import load_diagnostics  # noqa: E402
from droptools.snapshots import FLUID, read_snapshot, snapshot_paths  # noqa: E402
from droptools import figures  # noqa: E402  (matplotlib, Agg)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def pole(out):
    """1/b of the run's scene (scene.toml), 2 when it does not say."""
    import tomllib
    path = os.path.join(out, "scene.toml")
    b = tomllib.load(open(path, "rb")).get("material", {}).get("b", 0.5) if os.path.exists(path) else 0.5
    return 1.0 / b


def energies(d, t, tlabel, out, plots):
    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    axes[0].plot(t, d["kinetic_energy"], label="kinetic")
    axes[0].set_ylabel("kinetic energy (reduced)")
    for k in ("internal_energy", "potential_energy", "total_energy"):
        axes[1].plot(t, d[k] - d[k][0], label=k.replace("_", " ") + " - initial")
    axes[1].set_ylabel("change since the start (reduced)")
    axes[1].set_xlabel(tlabel)
    for a in axes:
        a.legend(fontsize=8)
    fig.suptitle(f"{out}: energies")
    fig.tight_layout()
    fig.savefig(os.path.join(plots, "energies.png"), dpi=100)
    plt.close(fig)


def shape(d, t, tlabel, physical, out, plots):
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    unit = " (mm)" if physical else " (reduced)"
    suffix = "_mm" if physical else ""
    axes[0].plot(t, d["spread_diameter" + suffix])
    axes[0].set_ylabel("spread diameter" + unit)
    axes[1].plot(t, d["apex_height" + suffix])
    axes[1].set_ylabel("apex height" + unit)
    axes[2].plot(t, d["max_density"])
    p = pole(out)
    axes[2].axhline(p, color="k", lw=0.5, ls=":")
    axes[2].set_ylabel(f"largest density (reduced; pole 1/b = {p:g})")
    axes[2].set_xlabel(tlabel)
    fig.suptitle(f"{out}: shape (diagnostics.csv)")
    fig.tight_layout()
    fig.savefig(os.path.join(plots, "shape.png"), dpi=100)
    plt.close(fig)


def snapshots(files, count, plots):
    pick = [files[int(round(k))] for k in np.linspace(0, len(files) - 1, min(count, len(files)))]
    frames = [read_snapshot(f, ("kind", "position", "velocity")) for f in pick]
    scale = frames[0]["mm"] or 1.0
    unit = "mm" if frames[0]["mm"] else "reduced"
    speeds = [np.linalg.norm(s["velocity"], axis=1) for s in frames]
    vmax = max(float(v[s["kind"] == FLUID].max(initial=0.0)) for s, v in zip(frames, speeds)) or 1.0
    # Frame the fluid (the wall may be far wider), with a margin.
    fl = [s["position"][s["kind"] == FLUID, :2] * scale for s in frames if (s["kind"] == FLUID).any()]
    lo, hi = np.min([x.min(axis=0) for x in fl], axis=0), np.max([x.max(axis=0) for x in fl], axis=0)
    pad = 0.08 * (hi - lo).max()
    lo, hi = lo - pad, hi + pad
    cols = min(4, len(frames))
    rows_n = (len(frames) + cols - 1) // cols
    fig, axes = plt.subplots(rows_n, cols, figsize=(4 * cols, 3.6 * rows_n), squeeze=False, constrained_layout=True)
    for ax, s, speed in zip(axes.flat, frames, speeds):
        x, fluid = s["position"] * scale, s["kind"] == FLUID
        sc = ax.scatter(x[fluid, 0], x[fluid, 1], c=speed[fluid], s=1, cmap="viridis", vmin=0, vmax=vmax)
        ax.scatter(x[~fluid, 0], x[~fluid, 1], c="0.5", s=0.5)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_xlabel(f"x ({unit})")
        ax.set_ylabel(f"y ({unit})")
        ax.set_title(f"t = {s['time_ms']:.2f} ms" if s["time_ms"] is not None else f"t = {s['time']:.2f} (reduced)")
    for ax in list(axes.flat)[len(frames):]:
        ax.axis("off")
    fig.colorbar(sc, ax=axes, shrink=0.6, label="speed (reduced)")
    fig.savefig(os.path.join(plots, "snapshots.png"), dpi=80)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description="Plots of one run: PNGs written into OUTPUT_DIR/plots/.",
                                epilog="Needs numpy, h5py, matplotlib (scripts/prelude.sh makes .venv); --analysis "
                                       "needs a dropmpi binary with `analyse`.")
    p.add_argument("out", metavar="OUTPUT_DIR")
    p.add_argument("--snapshots", type=int, default=8, metavar="K", help="snapshots in snapshots.png (default 8)")
    p.add_argument("--analysis", action="store_true", help="also the figures from `dropmpi analyse`")
    if len(sys.argv) == 1:
        print(__doc__)
        sys.exit(2)
    args = p.parse_args()
    out = args.out
    if not os.path.isfile(os.path.join(out, "diagnostics.csv")):
        sys.exit(f"plot.py: {out}: no diagnostics.csv (not a dropmpi output directory)")
    try:
        d = load_diagnostics(out)
    except ValueError as e:
        sys.exit(f"plot.py: {e}")
    physical = "time_ms" in d
    t = d["time_ms"] if physical else d["time"]
    tlabel = "time (ms)" if physical else "time (reduced)"
    plots = os.path.join(out, "plots")
    os.makedirs(plots, exist_ok=True)
    energies(d, t, tlabel, out, plots)
    shape(d, t, tlabel, physical, out, plots)
    made = ["energies.png", "shape.png"]
    files = snapshot_paths(out)
    if files:
        snapshots(files, args.snapshots, plots)
        made.append("snapshots.png")
    if args.analysis:
        from droptools.analysis import AnalysisError, analyse
        try:
            a = analyse(out, particles=bool(files))
        except AnalysisError as e:
            sys.exit(f"plot.py: {e}")
        for name, fn in (("sequence", figures.fig_sequence), ("spread-apex", figures.fig_spread_apex),
                         ("fragments", figures.fig_fragments), ("psi6", figures.fig_psi6)):
            fn(a, out, os.path.join(plots, f"{name}.png"))
            made.append(f"{name}.png")
    print(f"plot.py: wrote {plots}/" + ", ".join(made))


if __name__ == "__main__":
    main()
