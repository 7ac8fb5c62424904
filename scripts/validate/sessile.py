"""Static contact angle (paper Fig. 11: about 100.5 deg; physics.md §11: 8 deg).

A drop set down on the wall at rest settles under gravity (validate.sh case
sessile). Method, per snapshot of the last 30 ms:
  surface particles: about the fluid's centroid, in each of 120 angular bins
    the particle farthest from the centroid;
  fit: an algebraic (Kasa) least-squares circle through the surface particles
    higher than LIFT above the contact line, so the few rows the wall's core
    flattens do not enter;
  contact line: the height y0 of the lowest fluid particle;
  angle: theta = arccos(-(yc - y0) / R) through the liquid (90 deg when the
    circle's centre is on the contact line, 180 deg for a circle that only
    touches it).
The angle reported is the mean over those snapshots, with their spread.
"""
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from common import figure_path, fluid, load_csv, read_snapshot, snapshots, verdict, write_results

root = sys.argv[1]
TARGET, TOL = 100.5, 8.0
LIFT = 3.0  # lattice units above the contact line (a little more than the wall's core range and h)
BINS = 120
SETTLED_MS = 30.0


def surface(x):
    c = x.mean(axis=0)
    d = x - c
    ang = np.arctan2(d[:, 1], d[:, 0])
    r = np.hypot(d[:, 0], d[:, 1])
    b = ((ang + np.pi) / (2 * np.pi) * BINS).astype(int) % BINS
    pick = [np.flatnonzero(b == k)[np.argmax(r[b == k])] for k in range(BINS) if (b == k).any()]
    return x[pick]


def circle(p):
    a = np.column_stack([p[:, 0], p[:, 1], np.ones(len(p))])
    rhs = -(p[:, 0] ** 2 + p[:, 1] ** 2)
    (dd, ee, ff), *_ = np.linalg.lstsq(a, rhs, rcond=None)
    xc, yc = -dd / 2, -ee / 2
    return xc, yc, np.sqrt(xc ** 2 + yc ** 2 - ff)


def angle(x):
    y0 = x[:, 1].min()
    s = surface(x)
    s = s[s[:, 1] > y0 + LIFT]
    xc, yc, R = circle(s)
    cosine = np.clip(-(yc - y0) / R, -1, 1)
    return np.degrees(np.arccos(cosine)), (xc, yc, R, y0, s)


rows, lines = [], ["| drop diameter | fluid particles | angle (deg, mean of snapshots) | spread over snapshots | snapshots | KE at the end / KE max | apex change over the last 30 ms |",
                   "|---|---|---|---|---|---|---|"]
runs = [r for r in ("d39.6", "d56.0") if os.path.exists(f"{root}/sessile/{r}/diagnostics.csv")]
fig, axes = plt.subplots(1, max(1, len(runs)), figsize=(6 * max(1, len(runs)), 4))
axes = np.atleast_1d(axes)
for ax, name in zip(axes, runs):
    out = f"{root}/sessile/{name}"
    d = load_csv(out)
    end_ms = d["time_ms"][-1]
    late = d["time_ms"] >= end_ms - SETTLED_MS
    apex_change = (d["apex_height"][late].max() - d["apex_height"][late].min()) / d["apex_height"][late].mean()
    ke_ratio = d["kinetic_energy"][-1] / d["kinetic_energy"].max()
    paths = snapshots(out)
    angles, last = [], None
    mm = d["spread_diameter_mm"][0] / d["spread_diameter"][0]
    for p in paths:
        s = read_snapshot(p)
        if s["time"] * (d["time_ms"][-1] / d["time"][-1]) < end_ms - SETTLED_MS:
            continue
        x, _, _ = fluid(s)
        a, last = angle(x)
        angles.append(a)
        lastx = x
    angles = np.array(angles)
    mean, spread = angles.mean(), angles.max() - angles.min()
    lines.append(f"| {name[1:]} | {len(lastx)} | {mean:.1f} | {angles.min():.1f}-{angles.max():.1f} | {len(angles)} | {ke_ratio:.1e} | {100 * apex_change:.1f} % |")
    rows.append(dict(quantity=f"static contact angle, D {name[1:]}", measured=f"{mean:.1f} deg",
                     target=f"{TARGET} +-{TOL:.0f} deg", verdict=verdict(abs(mean - TARGET) <= TOL) + f" ({mean - TARGET:+.1f} deg)"))
    xc, yc, R, y0, s = last
    ax.scatter(lastx[:, 0] * mm, lastx[:, 1] * mm, s=1, c="C0")
    ax.scatter(s[:, 0] * mm, s[:, 1] * mm, s=6, c="C3", label="surface particles fitted")
    th = np.linspace(0, 2 * np.pi, 400)
    ax.plot((xc + R * np.cos(th)) * mm, (yc + R * np.sin(th)) * mm, "k-", lw=0.7, label="circle fit")
    ax.axhline(y0 * mm, color="k", lw=0.5, ls=":")
    ax.set_aspect("equal")
    ax.set_ylim((y0 - 0.1 * R) * mm, (yc + 1.1 * R) * mm)
    ax.set_title(f"D {name[1:]}: {mean:.1f} deg at {end_ms:.0f} ms")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(fontsize=7, loc="upper right")
fig.tight_layout()
fig.savefig(figure_path("sessile.png"), dpi=110)
text = ("`input/impact.toml` with the drop set down at rest (0.01 m/s), 100x water's viscosity so that it settles within "
        "the run (a static angle does not depend on the viscosity), 150 ms, wall strength 30, gravity of the 2.8 mm water "
        "drop (Bo 0.26). " + __doc__.split("\n\n")[1].replace("\n", " ") + "\n\n" + "\n".join(lines))
write_results(root, "sessile", "Static contact angle (paper Fig. 11)", rows, text, ["sessile.png"])
