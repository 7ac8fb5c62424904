#!/usr/bin/env python3
"""Small-amplitude oscillation (docs/model.md): mode 2 of a 2D drop.

q(t) = (<x^2> - <y^2>) / (<x^2> + <y^2>) about the centroid, from snapshots
every time unit, and q_mean, its mean over the second half of the run (the
shape the drop settles to: 0 for a round drop). The extrema of q - q_mean
alternate in sign every half period; the period is twice their mean spacing,
the damping rate the slope of ln |q - q_mean| over the start (the stretched
drop at rest) and the first two extrema. Targets: 2 pi sqrt(rho R^3 / (6
gamma)) with the Laplace gamma (10 %), and 4 nu / R^2 (25 %), nu = eta / rho.
Also: the period at three radii and at a larger stretch.

usage: scripts/validate/oscillation.py ROOT   (ROOT: out/validate; scripts/validate.sh
       oscillation, after laplace: it reads ROOT/laplace/gamma.json)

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
from common import centre_radius, figure_path, verdict, write_results  # noqa: E402
from droptools.snapshots import fluid, read_snapshot, snapshot_paths  # noqa: E402

root = sys.argv[1]
ETA = 0.5


def measure(out):
    """q(t), its kept extrema, R and the centre density of one run."""
    t, q, radius, rho_c = [], [], [], []
    for path in snapshot_paths(out):
        s = fluid(read_snapshot(path, ("kind", "position", "density")))
        x, rho = s["position"], s["density"]
        c = x.mean(axis=0)
        dx = x - c
        sx, sy = (dx[:, 0] ** 2).mean(), (dx[:, 1] ** 2).mean()
        t.append(s["time"])
        q.append((sx - sy) / (sx + sy))
        _, R, rc = centre_radius(x, rho)
        radius.append(R)
        rho_c.append(rc)
    t, q = np.array(t), np.array(q)
    mean = q[len(q) // 2:].mean()
    dev = q - mean
    # Extrema: sign changes of the discrete derivative, keeping one per half period.
    ext = [k for k in range(1, len(q) - 1) if (dev[k] - dev[k - 1]) * (dev[k + 1] - dev[k]) < 0 and abs(dev[k]) > 0.02 * abs(dev).max()]
    kept = []
    for k in ext:
        if kept and np.sign(dev[k]) == np.sign(dev[kept[-1]]):
            if abs(dev[k]) > abs(dev[kept[-1]]):
                kept[-1] = k
            continue
        kept.append(k)
    return t, q, dev, kept, float(np.mean(radius)), float(np.mean(rho_c))


t, q, dev, kept, R, rho = measure(f"{root}/oscillation/run")
mean = float(q[len(q) // 2:].mean())
gamma = json.load(open(f"{root}/laplace/gamma.json"))["2.5,0.4"]
nu = ETA / rho
period_theory = 2 * np.pi * np.sqrt(rho * R ** 3 / (6 * gamma))
damping_theory = 4 * nu / R ** 2
rows = []
if len(kept) >= 3:
    te = t[kept]
    period = 2 * np.diff(te).mean()
    # The stretched start (at rest: an extremum) and the first two extrema:
    # later ones are within the noise of the drop's final, deformed shape.
    fit_t = np.concatenate([[t[0]], te[:2]])
    fit_a = np.abs(np.concatenate([[dev[0]], dev[kept][:2]]))
    damping = -np.polyfit(fit_t, np.log(fit_a), 1)[0]
    implied = (2 * np.pi / period) ** 2 * rho * R ** 3 / 6
    e_p, e_d = period / period_theory - 1, damping / damping_theory - 1
    rows.append(dict(quantity="mode-2 period", measured=f"{period:.1f}", target=f"{period_theory:.1f} +-10 % (2 pi sqrt(rho R^3/(6 gamma)), gamma {gamma:.2f}, R {R:.2f})",
                     verdict=verdict(abs(e_p) <= 0.10) + f" ({100 * e_p:+.0f} %)"))
    rows.append(dict(quantity="gamma implied by the period (6 gamma = omega^2 rho R^3)", measured=f"{implied:.2f}", target=f"Laplace gamma {gamma:.2f}",
                     verdict=verdict(abs(implied / gamma - 1) <= 0.2) + f" ({100 * (implied / gamma - 1):+.0f} %)"))
    rows.append(dict(quantity="damping rate (start and first two extrema)", measured=f"{damping:.2e}", target=f"{damping_theory:.2e} +-25 % (4 nu / R^2, nu = {nu:.3f})",
                     verdict=verdict(abs(e_d) <= 0.25) + f" ({100 * e_d:+.0f} %)"))
else:
    rows.append(dict(quantity="mode-2 period", measured=f"{len(kept)} extrema found", target="at least 3", verdict="**miss**"))
# A liquid drop ends round; q_mean is the mean of the second half of the run.
rows.append(dict(quantity="shape at rest: q after the oscillation (mean of the second half)", measured=f"{mean:+.4f}",
                 target="0 (a liquid drop ends round; |q| < 0.005)", verdict=verdict(abs(mean) < 0.005)))
# The period at three radii: capillary waves give T ~ R^1.5 at a fixed gamma.
series = []
for name in ("d25.5", "run", "d51.1"):
    out = f"{root}/oscillation/{name}"
    if not os.path.exists(f"{out}/diagnostics.csv"):
        continue
    tt, _, _, kk, RR, rr = measure(out)
    if len(kk) >= 3:
        P = 2 * np.diff(tt[kk]).mean()
        series.append((RR, rr, P, (2 * np.pi / P) ** 2 * rr * RR ** 3 / 6, len(kk)))
series_text = ""
if len(series) >= 2:
    Rs, Ps = np.array([s[0] for s in series]), np.array([s[2] for s in series])
    exponent = np.polyfit(np.log(Rs), np.log(Ps), 1)[0]
    rows.append(dict(quantity=f"period scaling T ~ R^x over R = {Rs.min():.1f}-{Rs.max():.1f}", measured=f"x = {exponent:.2f}",
                     target="1.5 +-0.15 (capillary; elastic would be 1)", verdict=verdict(abs(exponent - 1.5) <= 0.15)))
    series_text = ("\n\nThe period at three radii (same scene, drop diameter changed; the larger drop runs longer):\n\n"
                   "| R | centre density | period | extrema used | gamma implied by the period |\n|---|---|---|---|---|\n" +
                   "\n".join(f"| {a:.2f} | {b:.4f} | {c:.1f} | {e} | {d:.2f} |" for a, b, c, d, e in series))
amp = f"{root}/oscillation/stretch1.3"
if os.path.exists(f"{amp}/diagnostics.csv") and len(kept) >= 3:
    ta, _, _, ka, Ra, ra = measure(amp)
    if len(ka) >= 3:
        Pa = 2 * np.diff(ta[ka]).mean()
        P1 = 2 * np.diff(t[kept]).mean()
        rows.append(dict(quantity=f"period at stretch 1.3 against stretch 1.1 (R {R:.1f})", measured=f"{Pa:.1f} against {P1:.1f} ({100 * (Pa / P1 - 1):+.0f} %)",
                         target="reported (capillary theory: the same at small amplitude)", verdict="reported"))
        series_text += (f"\n\nAt stretch 1.3 (a three times larger first swing) the period is {Pa:.1f} against {P1:.1f} at 1.1, "
                        f"implied gamma {(2 * np.pi / Pa) ** 2 * ra * Ra ** 3 / 6:.2f}.")
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(t, q, lw=0.8)
ax.plot(t[kept], q[kept], "o", ms=4)
ax.set_xlabel("time (reduced)")
ax.set_ylabel("(<x^2> - <y^2>) / (<x^2> + <y^2>)")
ax.set_title("Mode-2 oscillation of a stretched drop")
fig.tight_layout()
fig.savefig(figure_path("oscillation.png"), dpi=110)
n_fluid = fluid(read_snapshot(snapshot_paths(f"{root}/oscillation/run")[0], ("kind",))).rows()
said = (f"mode-2 period {period:.1f} against {period_theory:.1f} from the Laplace gamma {gamma:.2f}: the period implies gamma "
        f"{implied:.2f}; damping rate {damping:.2e} against 4 nu / R^2 = {damping_theory:.2e}") if len(kept) >= 3 else ""
write_results(root, "oscillation", "Small-amplitude oscillation (mode 2)", rows,
              f"`input/validate/oscillation.toml`: {n_fluid} particles relaxed at T 0.4, stretched 10 % along x, shear viscosity eta = {ETA} "
              f"(no beta term), 50000 steps of dt 0.01. R = {R:.2f} and centre density {rho:.4f} (mean over the run)." + series_text,
              ["oscillation.png"], summary=said)
