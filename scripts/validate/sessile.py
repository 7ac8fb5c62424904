#!/usr/bin/env python3
"""Static contact angle (paper Fig. 11: about 100.5 deg; our tolerance 8 deg).

A drop set down on the wall at rest settles under gravity (scripts/validate.sh case
sessile). The angle of each snapshot is `dropmpi analyse`'s (docs/analysis.md, "Contact
angle": a circle fitted through the main drop's surface particles above the rows the
wall's core flattens, theta = arccos(-(y_c - y0)/R) through the liquid); reported here is
the mean over the snapshots of the last SETTLED_MS, with their range, and the binary's
angle of the drop at rest when it is.

usage: scripts/validate/sessile.py ROOT     (ROOT: out/validate; scripts/validate.sh sessile)

Needs numpy, h5py, matplotlib (scripts/prelude.sh makes .venv) and a dropmpi binary with
`analyse`.
"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from common import analysis_of, figure_path, scene, verdict, write_results  # noqa: E402
from droptools.analysis import mm_per_unit  # noqa: E402
from droptools.diagnostics import load_diagnostics  # noqa: E402
from droptools.snapshots import FLUID, read_snapshot, snapshot_paths, step_of  # noqa: E402
from droptools import figures  # noqa: E402,F401  (matplotlib, Agg)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

root = sys.argv[1]
TARGET, TOL = 100.5, 8.0
SETTLED_MS = 30.0

rows, found = [], []
lines = ["| drop diameter | fluid particles | angle (deg, mean of snapshots) | range over snapshots | snapshots | "
         f"angle at rest (binary) | KE at the end / KE max | apex change over the last {SETTLED_MS:.0f} ms |",
         "|---|---|---|---|---|---|---|---|"]
runs = [r for r in ("d39.6", "d56.0") if os.path.exists(f"{root}/sessile/{r}/scene.toml")]
fig, axes = plt.subplots(1, max(1, len(runs)), figsize=(6 * max(1, len(runs)), 4))
axes = np.atleast_1d(axes)
for ax, name in zip(axes, runs):
    out = f"{root}/sessile/{name}"
    a, err = analysis_of(out, particles=True)
    if a is None:
        lines.append(f"| {name[1:]} | - | analysis refused: {err[-100:]} | - | - | - | - | - |")
        rows.append(dict(quantity=f"static contact angle, D {name[1:]}", measured="no analysis", target=f"{TARGET} +-{TOL:.0f} deg",
                         verdict="**miss** (" + err[-80:] + ")"))
        continue
    d = load_diagnostics(out)
    end_ms = a["run"]["end_ms"]
    late = d["time_ms"] >= end_ms - SETTLED_MS
    apex_change = (d["apex_height"][late].max() - d["apex_height"][late].min()) / d["apex_height"][late].mean()
    ke_ratio = d["kinetic_energy"][-1] / d["kinetic_energy"].max()
    snaps = [s for s in a["snapshots"] if s["time_ms"] >= end_ms - SETTLED_MS and s.get("main")
             and s["main"]["contact_angle_deg"] is not None]
    angles = np.array([s["main"]["contact_angle_deg"] for s in snaps])
    at_rest = a["contact_angle_deg"]
    rest = "not at rest" if at_rest is None else f"{at_rest:.1f}"
    if not len(angles):
        lines.append(f"| {name[1:]} | {a['snapshots'][-1]['n_fluid']} | no snapshot in contact within the last {SETTLED_MS:.0f} ms | - | 0 | {rest} | {ke_ratio:.1e} | {100 * apex_change:.1f} % |")
        rows.append(dict(quantity=f"static contact angle, D {name[1:]}", measured="no angle", target=f"{TARGET} +-{TOL:.0f} deg", verdict="**miss**"))
        continue
    mean = float(angles.mean())
    lines.append(f"| {name[1:]} | {a['snapshots'][-1]['n_fluid']} | {mean:.1f} | {angles.min():.1f}-{angles.max():.1f} | {len(angles)} | "
                 f"{rest} | {ke_ratio:.1e} | {100 * apex_change:.1f} % |")
    rows.append(dict(quantity=f"static contact angle, D {name[1:]}", measured=f"{mean:.1f} deg",
                     target=f"{TARGET} +-{TOL:.0f} deg", verdict=verdict(abs(mean - TARGET) <= TOL) + f" ({mean - TARGET:+.1f} deg)"))
    found.append(f"D {name[1:]}: {mean:.1f} deg (paper {TARGET})")
    # The last snapshot with an angle: the main drop's particles, the contact line and the binary's angle
    # drawn as the tangents at the contact line's ends (the JSON gives no circle).
    s = snaps[-1]
    path = next(p for p in snapshot_paths(out) if step_of(p) == s["step"])
    snap = read_snapshot(path, ("kind", "position"))
    main = (snap["kind"] == FLUID) & (figures.per_particle(s["particles"]["cluster"], snap["kind"], -1) == 0)
    x = snap["position"][main]  # the main drop (cluster 0)
    mm = mm_per_unit(a)
    w = a["run"]["wall"]
    y0 = x[:, 1].min()
    foot = x[x[:, 1] - w["top"] < w["interaction_range"]] if w else x[x[:, 1] < y0 + 1]
    theta = np.radians(s["main"]["contact_angle_deg"])
    ax.scatter(x[:, 0] * mm, x[:, 1] * mm, s=1, c="C0")
    ax.axhline(y0 * mm, color="k", lw=0.5, ls=":")
    height = x[:, 1].max() - y0
    for x_end, sign in ((foot[:, 0].min(), 1), (foot[:, 0].max(), -1)):
        L = 0.4 * height
        ax.plot([x_end * mm, (x_end + sign * L * np.cos(theta)) * mm], [y0 * mm, (y0 + L * np.sin(theta)) * mm], "C3-", lw=1.2)
    ax.plot([], [], "C3-", label=f"contact angle {s['main']['contact_angle_deg']:.1f} deg (dropmpi analyse)")
    ax.set_aspect("equal")
    ax.set_ylim((y0 - 0.1 * height) * mm, (y0 + 1.15 * height) * mm)
    ax.set_title(f"D {name[1:]}: {mean:.1f} deg (mean), snapshot at {s['time_ms']:.0f} ms", fontsize=10)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(fontsize=7, loc="upper right")
fig.tight_layout()
fig.savefig(figure_path("sessile.png"), dpi=110)
sc = scene(f"{root}/sessile/{runs[0]}") if runs else {}
u = sc.get("units", {})
text = (f"`input/impact.toml` with the drop set down at rest ({u.get('speed', '?')}), {u.get('kinematic_viscosity', '?')} "
        f"(water is 1 cSt) so that it settles within the run (a static angle does not depend on the viscosity), to "
        f"{u.get('end', '?')}, wall strength {sc.get('wall', {}).get('strength', '?')}, gravity of the {u.get('diameter', '?')} "
        f"water drop. The angle of each snapshot from `dropmpi analyse` (docs/analysis.md, \"Contact angle\"); the mean over "
        f"the snapshots of the last {SETTLED_MS:.0f} ms. \"At rest\": the binary's angle of the last snapshot when the main "
        "drop's r.m.s. speed about its centre of mass is below its rest speed.\n\n" + "\n".join(lines))
write_results(root, "sessile", "Static contact angle (paper Fig. 11)", rows, text, ["sessile.png"],
              summary="static contact angle " + "; ".join(found) if found else "")
