#!/usr/bin/env python3
"""Laplace law (docs/model.md; paper §3): centre pressure against 1/R for N = 400..3200.

For each run the snapshots after the damped relaxation (steps >= 250 of the
run) are averaged. R is the radius of a disk of the drop's area at its
centre density, R = sqrt(N m / (pi rho_c)), with rho_c the mean density within
R/2 of the centroid (two fixed-point passes); p_c is the mean vdW pressure
(p_s - a rho^2, the snapshot column) within R/2. A straight-line fit
p_c = p0 + gamma / R gives the surface tension gamma. A second, independent
static measure: the excess free energy per unit perimeter (free_energy).

usage: scripts/validate/laplace.py ROOT [CASE]   (ROOT: out/validate; CASE: laplace (the paper's model, default) or laplace-VARIANT; scripts/validate.sh laplace;
       writes ROOT/laplace/gamma.json, which oscillation, coalescence and accuracy read)

Needs numpy, h5py, matplotlib (scripts/prelude.sh makes .venv).
"""
import glob
import json
import os
import re
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from common import centre_radius, figure_path, verdict, write_results  # noqa: E402
from droptools.snapshots import fluid, read_snapshot, snapshot_paths  # noqa: E402

root = sys.argv[1]
# The paper's model runs in ROOT/laplace/; each other model variant V (the
# impact scenes' defaults, docs/model.md §25) in ROOT/laplace-V/.
case_dir = sys.argv[2] if len(sys.argv) > 2 else "laplace"
variant = case_dir[len("laplace-"):] if case_dir.startswith("laplace-") else "paper"
runs = {}
for out in sorted(glob.glob(f"{root}/{case_dir}/h*-T*-d*")):
    if not os.path.isdir(out):
        continue
    m = re.search(r"h([\d.]+)-T([\d.]+)-d([\d.]+)$", out)
    h, t, dia = (float(g) for g in m.groups())
    samples = []
    for path in snapshot_paths(out):
        s = read_snapshot(path, ("kind", "position", "density", "pressure"))
        if s["step"] < 250:
            continue
        f = fluid(s)
        x, rho, p = f["position"], f["density"], f["pressure"]
        r, radius, _ = centre_radius(x, rho)
        inside = r < 0.5 * radius
        samples.append((radius, p[inside].mean(), rho[inside].mean(), len(x)))
    if samples:
        a = np.array(samples)
        runs.setdefault((h, t), []).append((a[:, 0].mean(), a[:, 1].mean(), a[:, 1].std(), a[:, 2].mean(), int(a[0, 3])))

A_VDW, B_VDW = 2.0, 0.5  # docs/model.md, equation of state (k = m = 1)


def lucy(r, H):
    q = np.clip(r / H, 0.0, 1.0)
    return 5.0 / (np.pi * H * H) * (1 + 3 * q) * (1 - q) ** 3


def free_energy(out, h, t):
    """F = sum_i [T ln(rho_i / (1 - b rho_i)) - a rhoL_i] of a run's last
    snapshot: the isothermal model's free energy (its pressure is
    rho^2 dF/drho with the short density rho and the long one rhoL, kernel
    H = 2h, computed here from the positions). The anti-clumping core's small
    energy is left out."""
    f = fluid(read_snapshot(snapshot_paths(out)[-1], ("kind", "position", "density")))
    x, rho = f["position"], f["density"]
    rho_long = np.zeros(len(x))
    for i in range(0, len(x), 500):
        r = np.linalg.norm(x[i:i + 500, None, :] - x[None, :, :], axis=2)
        rho_long[i:i + 500] = lucy(r, 2 * h).sum(axis=1)
    return len(x), float((t * np.log(rho / (1 - B_VDW * rho)) - A_VDW * rho_long).sum())


energies = {}
for out in sorted(glob.glob(f"{root}/{case_dir}/h*-T*-d*")):
    if os.path.isdir(out) and snapshot_paths(out):
        h, t, _ = (float(g) for g in re.search(r"h([\d.]+)-T([\d.]+)-d([\d.]+)$", out).groups())
        energies.setdefault((h, t), []).append(free_energy(out, h, t))


def surface_free_energy(h, t, rho_c):
    """gamma from F(N) = f N + beta sqrt(N) + c: the perimeter of a disk of N
    particles at density rho_c is 2 sqrt(pi N / rho_c), so gamma = beta / (2 sqrt(pi / rho_c))."""
    pts = energies.get((h, t), [])
    if len(pts) < 3:
        return None
    n = np.array([p[0] for p in pts], float)
    f = np.array([p[1] for p in pts])
    coef, *_ = np.linalg.lstsq(np.column_stack([n, np.sqrt(n), np.ones_like(n)]), f, rcond=None)
    return coef[1] / (2 * np.sqrt(np.pi / rho_c))


TABLE_CSV = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "src", "scene", "surface_tension.csv")
TABLE_HEADER = "dimension,kernel,mass,noise_temperature,temperature,h,gamma"


def model_of_runs():
    """(kernel, mass, k T_n) of this case's runs, from a run's scene.toml."""
    import tomllib
    out = next(o for o in sorted(glob.glob(f"{root}/{case_dir}/h*-T*-d*")) if os.path.isfile(f"{o}/scene.toml"))
    scene = tomllib.load(open(f"{out}/scene.toml", "rb"))
    m = scene.get("material", {})
    return (m.get("kernel", "lucy"), float(m.get("mass", 1.0)), float(scene.get("pair_noise", {}).get("temperature", 0.0)))


def write_surface_tension_table(model, fits):
    """Merge this model variant's gamma(T, h) into src/scene/surface_tension.csv,
    the table `[units]` reads (rows of other variants or (T, h) are kept)."""
    lines = open(TABLE_CSV).read().splitlines()
    comments = [l for l in lines if l.startswith("#")]
    rows = {}
    for l in lines:
        if l and not l.startswith("#") and l != TABLE_HEADER:
            f = l.split(",")
            rows[(int(f[0]), f[1], float(f[2]), float(f[3]), float(f[4]), float(f[5]))] = float(f[6])
    kernel, mass, noise = model
    changed = []
    for (h, t), v in fits.items():
        key = (2, kernel, mass, noise, t, h)
        g = round(v["gamma"], 2)
        if rows.get(key) != g:
            changed.append(f"T {t}, h {h}")
        rows[key] = g
    with open(TABLE_CSV, "w") as f:
        f.write("\n".join(comments + [TABLE_HEADER] + [f"{k[0]},{k[1]},{k[2]:g},{k[3]:g},{k[4]:g},{k[5]:g},{g:.2f}" for k, g in sorted(rows.items())]) + "\n")
    noise_text = f", pair noise k T_n {noise:g}" if noise > 0 else ", no pair noise"
    return (f"These gamma(T, h) ({kernel} kernel, m {mass:g}{noise_text}) are rows of the table the `[units]` mapping uses, "
            "`src/scene/surface_tension.csv`, written by this script from these runs"
            + (f" (changed: {'; '.join(changed)})." if changed else " (unchanged)."))


rows, table = [], {}
fig, ax = plt.subplots(figsize=(6, 4.5))
for (h, t), pts in sorted(runs.items()):
    pts.sort()
    R = np.array([p[0] for p in pts])
    P = np.array([p[1] for p in pts])
    inv = 1.0 / R
    gamma, p0 = np.polyfit(inv, P, 1)
    fit = p0 + gamma * inv
    r2 = 1 - ((P - fit) ** 2).sum() / ((P - P.mean()) ** 2).sum()
    gamma_f = surface_free_energy(h, t, float(np.mean([p[3] for p in pts])))
    table[(h, t)] = dict(gamma=gamma, p0=p0, r2=r2, n=[p[4] for p in pts], R=list(R), p=list(P), rho_c=[p[3] for p in pts], gamma_f=gamma_f)
    line, = ax.plot(inv, P, "o", label=f"h {h}, T {t}: gamma {gamma:.2f}")
    xs = np.linspace(0, inv.max() * 1.1, 20)
    ax.plot(xs, p0 + gamma * xs, "-", color=line.get_color(), lw=0.8)
    if (h, t) == (2.5, 0.4):
        rows.append(dict(quantity="linear: R^2 of p_c against 1/R (h 2.5, T 0.4)", measured=f"{r2:.4f}", target="> 0.95", verdict=verdict(r2 > 0.95)))
        small = P.max()
        rows.append(dict(quantity="intercept p0 (h 2.5, T 0.4)", measured=f"{p0:.4f}", target="near 0 (here: below 10 % of the largest p_c)",
                         verdict=verdict(abs(p0) < 0.1 * abs(small))))
        if gamma_f is not None:
            rows.append(dict(quantity="gamma from the free energy F(N) (h 2.5, T 0.4; a second, independent static measure)",
                             measured=f"{gamma_f:.3f}", target=f"Laplace gamma {gamma:.3f} +-20 %",
                             verdict=verdict(abs(gamma_f / gamma - 1) <= 0.2) + f" ({100 * (gamma_f / gamma - 1):+.0f} %)"))
        rows.append(dict(quantity="gamma = slope (h 2.5, T 0.4)", measured=f"{gamma:.3f}", target="paper's fit 5 (no tolerance given)",
                         verdict=verdict(gamma > 0) + (" (positive; differs from 5 by " + f"{100 * (gamma / 5 - 1):+.0f} %)")))
ax.set_xlabel("1 / R (reduced)")
ax.set_ylabel("centre pressure p_c (reduced)")
ax.set_xlim(left=0)
ax.legend(fontsize=7)
ax.set_title("Laplace law: p_c = p0 + gamma / R")
fig.tight_layout()
figure = "laplace.png" if variant == "paper" else f"laplace-{variant}.png"
fig.savefig(figure_path(figure), dpi=110)

lines = ["| h | T | N | R | centre density | p_c |", "|---|---|---|---|---|---|"]
for (h, t), v in sorted(table.items()):
    for n, R, p, rc in zip(v["n"], v["R"], v["p"], v["rho_c"]):
        lines.append(f"| {h} | {t} | {n} | {R:.2f} | {rc:.4f} | {p:.4f} |")
fits = ["| h | T | gamma (Laplace slope) | p0 | R^2 | gamma from F(N) |", "|---|---|---|---|---|---|"]
for (h, t), v in sorted(table.items()):
    gf = "-" if v["gamma_f"] is None else f"{v['gamma_f']:.3f}"
    fits.append(f"| {h} | {t} | {v['gamma']:.3f} | {v['p0']:.4f} | {v['r2']:.4f} | {gf} |")
json.dump({f"{h},{t}": v["gamma"] for (h, t), v in table.items()}, open(f"{root}/{case_dir}/gamma.json", "w"), indent=1)
table_note = write_surface_tension_table(model_of_runs(), table)
counts = sorted({n for v in table.values() for n in v["n"]})
text = (f"`input/validate/laplace.toml`: a disk of N = {', '.join(str(n) for n in counts)} particles (diameters 18.05-51.1 at spacing 0.8), "
        "3000 steps of damped relaxation at T, then 1000 isothermal steps; snapshots at 250-1000 averaged. "
        "R = sqrt(N/(pi rho_c)), p_c = mean vdW pressure within R/2. "
        "gamma from F(N): the model's isothermal free energy F = sum [T ln(rho/(1 - b rho)) - a rhoL] of each run's last "
        "snapshot, fitted as F = f N + beta sqrt(N) + c (`free_energy` in `scripts/validate/laplace.py`). "
        + table_note + "\n\n"
        "Fits:\n\n" + "\n".join(fits) + "\n\nRuns:\n\n" + "\n".join(lines))
said = []
for (h, t), v in sorted(table.items()):
    if v["gamma_f"] is not None:
        said.append(f"h {h}, T {t}: Laplace gamma {v['gamma']:.3f}, from F(N) {v['gamma_f']:.3f} ({100 * (v['gamma_f'] / v['gamma'] - 1):+.0f} %)")
    else:
        said.append(f"h {h}, T {t}: Laplace gamma {v['gamma']:.3f}")
title = "Laplace law and the surface tension table" + ("" if variant == "paper" else f": model variant {variant}")
write_results(root, case_dir, title, rows, text, [figure],
              summary="two static measures of gamma: " + "; ".join(said) if said else "")
