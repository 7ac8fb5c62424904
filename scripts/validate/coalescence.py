#!/usr/bin/env python3
"""Coalescence (paper Table 1, docs/model.md): the kinetic-energy
maxima of two tangent drops that merge and oscillate.

The KE of the merging pair peaks twice per oscillation period (the drop
passes through round with most speed). Peaks: common.ke_maxima.

usage: scripts/validate/coalescence.py ROOT   (ROOT: out/validate; scripts/validate.sh
       coalescence, after laplace: it reads ROOT/laplace/gamma.json)

Needs numpy, h5py, matplotlib (scripts/prelude.sh makes .venv).
"""
import json
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from common import centre_radius, figure_path, ke_maxima as maxima, verdict, write_results  # noqa: E402
from droptools.diagnostics import load_diagnostics  # noqa: E402
from droptools.snapshots import fluid, read_snapshot, snapshot_info, snapshot_paths  # noqa: E402

TABLE1 = [32, 90, 146, 203, 258, 311, 364, 414, 464]

root = sys.argv[1]


def elongation(out, at=56.0):
    best = min(snapshot_paths(out), key=lambda p: abs(snapshot_info(p)["time"] - at))
    s = fluid(read_snapshot(best, ("kind", "position")))
    x = s["position"]
    return (x[:, 0].max() - x[:, 0].min()) / (x[:, 1].max() - x[:, 1].min()), s["time"]


gamma = json.load(open(f"{root}/laplace/gamma.json"))["2.5,0.4"] if os.path.exists(f"{root}/laplace/gamma.json") else None
runs = [("beta", "beta = 1 only (docs/model.md, artificial viscosity)"), ("eta0.0", "eta = 0"), ("eta0.03", "eta = 0.03"), ("eta0.1", "eta = 0.1")]
rows, lines = [], ["| run | KE maxima (time) | mean interval | elongation at t = 56 |", "|---|---|---|---|"]
fig, ax = plt.subplots(figsize=(8, 4))
results = {}
for name, label in runs:
    out = f"{root}/coalescence/{name}"
    if not os.path.exists(f"{out}/diagnostics.csv"):
        continue
    d = load_diagnostics(out)
    t, ke = d["time"], d["kinetic_energy"]
    peaks = maxima(t, ke)
    intervals = np.diff(peaks)
    e, te = elongation(out)
    results[name] = (peaks, intervals, e)
    ax.plot(t, ke, lw=0.8, label=label)
    lines.append(f"| {label} | {', '.join(f'{p:.1f}' for p in peaks)} | {intervals.mean():.1f} | {e:.3f} (t = {te:.0f}) |")
ax.set_xlabel("time (reduced)")
ax.set_ylabel("kinetic energy (reduced)")
ax.set_yscale("log")
for tt in TABLE1:
    ax.axvline(tt, color="k", lw=0.3, ls=":")
ax.legend(fontsize=8)
ax.set_title("Coalescence: kinetic energy (dotted: paper Table 1 maxima)")
fig.tight_layout()
fig.savefig(figure_path("coalescence-ke.png"), dpi=110)

if "beta" in results:
    peaks, intervals, e = results["beta"]
    for k, target in enumerate(TABLE1):
        if k < len(peaks):
            err = peaks[k] / target - 1
            rows.append(dict(quantity=f"KE maximum {k + 1} (beta only)", measured=f"{peaks[k]:.1f}", target=f"{target} +-15 %", verdict=verdict(abs(err) <= 0.15) + f" ({100 * err:+.1f} %)"))
        else:
            rows.append(dict(quantity=f"KE maximum {k + 1} (beta only)", measured="none: the oscillation has decayed into the thermal jitter",
                             target=f"{target}", verdict="**miss** (damped out after the last maximum found)"))
    mean = intervals.mean()
    rows.append(dict(quantity=f"mean interval between all {len(peaks)} maxima found (beta only)", measured=f"{mean:.1f}", target="54 +-15 %", verdict=verdict(abs(mean / 54 - 1) <= 0.15) + f" ({100 * (mean / 54 - 1):+.1f} %)"))
    early = np.diff(peaks[:6]).mean()
    rows.append(dict(quantity="mean interval of maxima 1-6 (KE well above the jitter, see the figure)", measured=f"{early:.1f}", target="54 +-15 %", verdict=verdict(abs(early / 54 - 1) <= 0.15) + f" ({100 * (early / 54 - 1):+.1f} %)"))
    rows.append(dict(quantity="elongation (x extent / y extent) at t = 56", measured=f"{e:.3f}", target="paper Fig. 4: elongated (no number given)", verdict="reported"))
beta_out = f"{root}/coalescence/beta"
merged = fluid(read_snapshot(snapshot_paths(beta_out)[-1], ("kind", "position", "density"))) if "beta" in results else None
text = f"`input/coalescence.toml`: two relaxed disks of {merged.rows() // 2 if merged else '?'} particles, tangent, energy mode (T starts at 0.4), beta = 1, anti-clumping, kappa = 1, dt 0.01, 50000 steps; the sweep adds `[viscosity] shear = eta`.\n\n" + "\n".join(lines)
if gamma and "beta" in results:
    # The merged drop at the end: its particle count and centre density (common.centre_radius).
    n = merged.rows()
    _, R, rho = centre_radius(merged["position"], merged["density"])
    t2 = 2 * np.pi * np.sqrt(rho * R ** 3 / (6 * gamma))
    t3 = 2 * np.pi * np.sqrt(rho * R ** 3 / (8 * gamma))
    text += (f"\n\n**What the formulas predict** (merged drop N = {n}, centre density {rho:.3f} at the end, R = {R:.2f}, gamma = {gamma:.2f} from the Laplace case): "
             f"KE peaks twice per period, so the interval is half the period. 2D (n = 2 mode of a cylinder, omega^2 = 6 gamma/(rho R^3)): "
             f"interval {t2 / 2:.1f}. The 3D Rayleigh formula the paper uses (omega^2 = 8 gamma/(rho R^3)): interval {t3 / 2:.1f}. "
             f"With the paper's gamma = 5 these become {t2 / 2 * np.sqrt(gamma / 5):.1f} and {t3 / 2 * np.sqrt(gamma / 5):.1f}.")
    early = np.diff(results["beta"][0][:6]).mean()
    rows.append(dict(quantity="interval from the 2D formula with our gamma", measured=f"{t2 / 2:.1f}", target=f"measured (maxima 1-6) {early:.1f}",
                     verdict=verdict(abs(early / (t2 / 2) - 1) <= 0.15) + f" (measured {100 * (early / (t2 / 2) - 1):+.1f} %)"))
if len(results) > 1:
    text += "\n\n**The eta sweep.** " + " ".join(
        f"{name}: mean interval {r[1].mean():.1f}, {len(r[0])} maxima, last KE maximum at {r[0][-1]:.0f}." for name, r in results.items())
# Paper Fig. 4: the merging drops coloured by drop of origin.
SNAP_TIMES = (0, 10, 30, 56, 90, 146, 250, 500)
figures = ["coalescence-ke.png"]
if os.path.exists(f"{root}/coalescence/beta/diagnostics.csv"):
    paths = snapshot_paths(f"{root}/coalescence/beta")
    times = np.array([snapshot_info(p)["time"] for p in paths])
    fig, axes = plt.subplots(2, 4, figsize=(13, 6.5), constrained_layout=True)
    for ax, want in zip(axes.flat, SNAP_TIMES):
        s = fluid(read_snapshot(paths[int(np.argmin(abs(times - want)))], ("kind", "position", "origin")))
        x, origin = s["position"], s["origin"]
        ax.scatter(x[:, 0], x[:, 1], c=np.where(origin == 0, "tab:blue", "tab:red"), s=2)
        ax.set_xlim(-24, 24)
        ax.set_ylim(-21, 21)
        ax.set_aspect("equal")
        ax.set_title(f"t = {s['time']:.0f}")
        ax.set_xlabel("x (reduced)")
        ax.set_ylabel("y (reduced)")
    fig.suptitle("Coalescence (beta only), coloured by drop of origin (paper Fig. 4)")
    fig.savefig(figure_path("coalescence-snapshots.png"), dpi=80)
    figures.append("coalescence-snapshots.png")
    # How far particles of one drop entered the other by the last snapshot.
    s = fluid(read_snapshot(paths[-1], ("kind", "position", "origin")))
    x, origin = s["position"], s["origin"]
    axis = x[origin == 1].mean(axis=0) - x[origin == 0].mean(axis=0)
    axis /= np.linalg.norm(axis)
    proj = (x - x.mean(axis=0)) @ axis
    crossed = int(((origin == 0) & (proj > 2.0)).sum() + ((origin == 1) & (proj < -2.0)).sum())
    text += (f"\n\n**Snapshots** (paper Fig. 4, coloured by drop of origin): at t = {s['time']:.0f}, {crossed} of {len(x)} "
             "particles lie more than 2 length units inside the other drop's half (the paper describes the interface "
             "blurring by diffusion). Here the particles carry no thermal motion (the temperature is a field of the "
             "model, not particle jitter), so the two halves mix only by the flow itself.")
said = ""
if "beta" in results:
    pk = results["beta"][0]
    said = (f"KE maxima (beta only) at {', '.join(f'{p:.0f}' for p in pk[:6])}: mean interval of the first six "
            f"{np.diff(pk[:6]).mean():.1f} against the paper's 54")
write_results(root, "coalescence", "Coalescence (paper §3, Table 1)", rows, text, figures, summary=said)
