#!/usr/bin/env python3
"""Impact events from a run's diagnostics.csv, and a snapshot figure.

usage: impact_events.py OUTPUT_DIR [FIGURE.png]

Prints a Markdown table of: first contact, maximum spread, recoil, lift-off,
rebound apex, second contact and the second spread, in ms and mm. Events use
the attached-particle columns of diagnostics.csv:
  contact     bottom_height drops below the wall core range (the lowest
              particle feels the wall);
  maximum spread  the first maximum the film recoils from by RECOIL;
  lift-off    after the maximum spread, bottom_height rises above the range
              and stays there for at least HOLD_MS (so a bottom that only
              bobs across the range is not a lift-off);
  apex        the highest centre of mass after lift-off (only if it falls again);
  second contact  after lift-off, bottom_height below the range again.
"""
import csv
import glob
import sys

import numpy as np

# A lift-off must last this long (ms) to count: at the edge of the core the
# bottom of a gathering drop bobs in and out of range for a few ms.
HOLD_MS = 5.0
# The first maximum spread is the first one the film recoils from by this
# fraction (a later, larger spread after a recoil on the wall is reported apart).
RECOIL = 0.05


def load(out):
    rows = list(csv.DictReader(open(f"{out}/diagnostics.csv")))
    col = lambda k: np.array([float(r[k]) for r in rows])
    return {k: col(k) for k in rows[0].keys()}


def wall_range(out):
    text = open(f"{out}/scene.toml").read()
    section = text.split("[wall]")[1]
    for line in section.splitlines():
        if line.strip().startswith("range"):
            return float(line.split("=")[1])
    return 1.0


def first_maximum(spread, start, end, drop=RECOIL):
    """The first spread maximum after `start` that a recoil follows: the
    first sample that is the largest so far and after which the spread falls
    by `drop` (a fraction) before it exceeds that sample. The largest spread
    when none does (a film still spreading at the end)."""
    best = start
    for k in range(start, end):
        if spread[k] > spread[best]:
            best = k
        if spread[k] < (1 - drop) * spread[best]:
            return best
    return start + int(np.argmax(spread[start:end]))


def events(out):
    d = load(out)
    rng = wall_range(out)
    t, spread, bottom, com = d["time_ms"], d["spread_diameter_mm"], d["bottom_height"], d["com_y"]
    mm = d["spread_diameter_mm"][0] / d["spread_diameter"][0]
    ev = {}
    touching = bottom < rng * (1 - 1e-9)
    i0 = int(np.argmax(touching)) if touching.any() else None
    ev["first contact"] = (t[i0], None) if i0 is not None else None
    if i0 is None:
        return ev, t[-1]
    i_lift = None
    for k in range(i0, len(t)):
        if touching[k]:
            continue
        clear = ~touching[k:]
        stay = int(np.argmin(clear)) if not clear.all() else len(clear)
        if t[k + stay - 1] - t[k] >= HOLD_MS or k + stay == len(t):
            i_lift = k
            break
    end1 = i_lift if i_lift is not None else len(t)
    i_max = first_maximum(spread, i0, end1)
    ev["maximum spread"] = (t[i_max], spread[i_max])
    # Recoil: the smallest spread after the first maximum, before lift-off
    # or before the film spreads past its first maximum again.
    again = np.where(spread[i_max + 1:end1] > spread[i_max])[0]
    end_recoil = i_max + 1 + int(again[0]) if len(again) else end1
    i_min = i_max + int(np.argmin(spread[i_max:end_recoil]))
    ev["recoil (smallest spread before lift-off)"] = (t[i_min], spread[i_min])
    if i_lift is None and end_recoil < end1:
        # No lift-off: the film recoiled and spread again on the wall.
        i2 = end_recoil + int(np.argmax(spread[end_recoil:end1]))
        ev["spreads again without lifting off, largest"] = (t[i2], spread[i2])
    if i_lift is None:
        ev["lift-off"] = None
        return ev, t[-1]
    ev["lift-off"] = (t[i_lift], bottom[i_lift] * mm)
    back = np.where(touching[i_lift:])[0]
    i_back = i_lift + int(back[0]) if len(back) else None
    seg = com[i_lift : i_back if i_back is not None else len(t)]
    k = int(np.argmax(seg))
    falling = k < len(seg) - 1
    ev["rebound apex (centre of mass)"] = (t[i_lift + k], com[i_lift + k] * mm) if falling else None
    if i_back is None:
        ev["second contact"] = None
        return ev, t[-1]
    ev["second contact"] = (t[i_back], None)
    i2 = i_back + int(np.argmax(spread[i_back:]))
    if i2 == len(t) - 1:
        ev["second maximum spread (still growing at the end)"] = (t[i2], spread[i2])
    else:
        ev["second maximum spread"] = (t[i2], spread[i2])
    return ev, t[-1]


def figure(out, png, times=(0, 3, 10.6, 20, 27, 30, 40, 56)):
    import h5py
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = sorted(glob.glob(f"{out}/snapshots/*.h5"))
    def tms(f):
        with h5py.File(f) as h:
            return h.attrs["time"] * h.attrs["time_unit_s"] * 1e3
    ft = np.array([tms(f) for f in files])
    fig, axes = plt.subplots(4, 2, figsize=(12, 12), constrained_layout=True)
    for ax, want in zip(axes.flat, times):
        f = files[int(np.argmin(abs(ft - want)))]
        with h5py.File(f) as h:
            x = h["particles/position"][:] * h.attrs["length_unit_m"] * 1e3
            v = h["particles/velocity"][:]
            fluid = h["particles/kind"][:] == 0
        speed = np.linalg.norm(v, axis=1)
        sc = ax.scatter(x[fluid, 0], x[fluid, 1], c=speed[fluid], s=0.5, cmap="viridis", vmin=0, vmax=0.8)
        ax.axhline(0, color="k", lw=1)
        ax.set_xlim(-8, 8); ax.set_ylim(-0.3, 9); ax.set_aspect("equal")
        ax.set_title(f"t = {tms(f):.1f} ms"); ax.set_xlabel("x (mm)"); ax.set_ylabel("y (mm)")
    fig.colorbar(sc, ax=axes, shrink=0.6, label="speed (reduced)")
    fig.savefig(png, dpi=70)


if __name__ == "__main__":
    out = sys.argv[1]
    ev, end = events(out)
    print("| event | time (ms) | size (mm) |")
    print("|---|---|---|")
    for name, val in ev.items():
        if val is None:
            print(f"| {name} | not within the run (ends at {end:.1f} ms) | |")
        else:
            t, size = val
            print(f"| {name} | {t:.2f} | {'' if size is None else f'{size:.2f}'} |")
    if len(sys.argv) > 2:
        figure(out, sys.argv[2])
