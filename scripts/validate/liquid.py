#!/usr/bin/env python3
"""A liquid, not a polycrystal (issue 13, docs/model.md §25): does a 2D drop behave like a
liquid, for each model variant ("remedy") run by `scripts/validate.sh liquid`?

For every variant directory ROOT/liquid/<variant>/ (runs of input/validate/liquid.toml and
input/validate/liquid-coalescence.toml with the variant's --set keys):

- mode2-d25.5, mode2-d36.1, mode2-d51.1: relaxed drops stretched 5 % along x. From
  q(t) = (<x^2> - <y^2>) / (<x^2> + <y^2>) about the centroid, a least-squares fit of
  q = q0 + A exp(-lambda t) cos(omega t + phi) [+ B exp(-mu t), a creep of the shape the
  drop rings about, kept only where it fits much better] over three periods from the first
  trough (linear in q0 and the amplitudes, searched on a grid in omega, lambda and mu, then
  refined; `fit_damped`) gives the period and the damping rate. The period implies
  gamma = rho R^3 omega0^2 / 6 with omega0^2 = omega^2 + lambda^2 (2D Rayleigh, n = 2), R = sqrt(N m / (pi rho_c)) and rho_c
  from common.centre_radius with the run's particle mass. Targets: the static (Laplace)
  gamma of ROOT/laplace/gamma.json within 15 %; Lamb's 4 nu / R^2 (nu = eta / rho_c) within
  30 %. The variant's own static gamma (centre pressure against 1/R of the three drops over
  the last quarter of their runs) is reported beside it: a remedy may change gamma itself.
- q_rest, the mean q over the last 25 % of the run, of mode2-d36.1 and of stretch1.02-d36.1
  (stretched 2 %): a liquid drop ends round, |q_rest| < 0.003; "stalls" when it is at rest
  (q's spread over that quarter below half of |q_rest|) but not round.
- psi6: the bulk median |psi6| of the main drop (`dropmpi analyse`, docs/analysis.md) of
  mode2-d36.1 at its first snapshot (the relaxed drop, which is still close to the square
  lattice it was built on: reported only) and at the end (target below 0.6; a hexagonal
  crystal is near 1, random positions about 0.35).
- coalescence (input/validate/liquid-coalescence.toml: input/coalescence.toml made
  isothermal, which [pair_noise] needs, to t = 500): the fraction of particles that started in
  one drop (by the side of the plane through the pair's centroid perpendicular to the line
  of the two drops' centres) and are on the other side of that plane at the end. Target:
  at least 10 % (CROSS_MIN: the interface row of a drop that does not mix gives about 3 %);
  the count deeper than 2 beyond the plane is reported beside it.
- cost: fluid particle-steps per second and neighbour-list entries per particle (the logs'
  end lines: loop wall seconds, particle-steps/s and pairs/s), the kernel neighbours within h
  of a bulk particle (from the last snapshot of mode2-d36.1), and the wall-clock of the
  variant's runs (their .cost.json).

Writes ROOT/liquid/results.json (one table, a row per measure per variant) and
docs/figures/validation/liquid.png (q(t) per variant and radius, |psi6| and crossing per
variant).

usage: scripts/validate/liquid.py ROOT   (ROOT: out/validate; scripts/validate.sh liquid;
       reads ROOT/laplace/gamma.json when present, else uses gamma 2.30)

Needs numpy, h5py, matplotlib (scripts/prelude.sh makes .venv).
"""
import glob
import json
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from common import REPO, analysis_of, centre_radius, figure_path, run_cost, scene, verdict, write_results  # noqa: E402
from droptools.snapshots import fluid, read_snapshot, snapshot_paths  # noqa: E402

root = sys.argv[1]
RADII = ("mode2-d25.5", "mode2-d36.1", "mode2-d51.1")
MAIN = "mode2-d36.1"
SMALL = "stretch1.02-d36.1"
COAL = "coalescence"
# At rest with the impact scene's dissipation (beta 1, eta 0.04), to t = 300.
REST_IMPACT = "rest-impact-d36.1"
# The order of the variants in the tables (scripts/validate.sh's, cheapest first); any other
# directory found is appended in name order.
ORDER = ["paper", "wendland", "noise", "wendland-noise", "neighbours2"]
GAMMA_TOL, DAMP_TOL, Q_REST_MAX, PSI6_MAX = 0.15, 0.30, 0.003, 0.6
PERIODS_FITTED = 3
# Interdiffusion threshold. A merged drop that does not mix still has particles across the
# mid-plane: its interface, a grain boundary in the paper's model, wanders by a row or so
# (the paper's model at t = 500: 32 of 968, 3.3 %, all but one within DEEP of the plane;
# in the energy mode of input/coalescence.toml 29, none deeper). Particles that diffuse
# with coefficient D cross a plane from both sides, after a time t, as a fraction
# f = 4 sqrt(D t / pi) / (pi R) of a disk of radius R cut by a diameter (the step profile's
# erfc tail). For the merged drop (R 13.2) at t = 500, f = 10 % needs an r.m.s.
# displacement sqrt(4 D t) = 3.7, five neighbour distances (0.76), D = 7e-3: particles have
# left their cages, which a solid's do not. A liquid of the Lennard-Jones triple point's D
# (about 0.03 sigma^2 / tau, roughly 0.015 here with sigma = 0.76, tau = sigma / sqrt(T))
# would give about 15 %. 10 % is three times the non-mixing floor; 5 % would be passed by
# a boundary that wanders by two rows. The count deeper than DEEP (2.6 neighbour
# distances, the measure of scripts/validate/coalescence.py) is reported beside it: 0 or 1
# without mixing.
CROSS_MIN = 0.10
DEEP = 2.0
GAMMA_DEFAULT = 2.30


def variants():
    found = sorted(os.path.basename(d) for d in glob.glob(f"{root}/liquid/*") if os.path.isdir(d))
    return [v for v in ORDER if v in found] + [v for v in found if v not in ORDER]


def has_run(out):
    return os.path.exists(f"{out}/diagnostics.csv") and bool(snapshot_paths(out))


def mass_of(out, snap=None):
    """The particle mass: the snapshot's `mass` attribute, else the run's scene.toml, else 1."""
    if snap is not None and snap.get("mass") is not None:
        return float(snap["mass"])
    return float(scene(out).get("material", {}).get("mass", 1.0))


def measure(out):
    """q(t), and the drop's R, centre density, centre pressure per snapshot, of one run."""
    t, q, R, rho, p = [], [], [], [], []
    mass = None
    for path in snapshot_paths(out):
        s = fluid(read_snapshot(path, ("kind", "position", "density", "pressure")))
        if mass is None:
            mass = mass_of(out, s)
        x = s["position"]
        dx = x - x.mean(axis=0)
        sx, sy = (dx[:, 0] ** 2).mean(), (dx[:, 1] ** 2).mean()
        r, radius, rc = centre_radius(x, s["density"], mass)
        t.append(s["time"])
        q.append((sx - sy) / (sx + sy))
        R.append(radius)
        rho.append(rc)
        p.append(s["pressure"][r < 0.5 * radius].mean())
    return dict(t=np.array(t), q=np.array(q), R=np.array(R), rho=np.array(rho), p=np.array(p), mass=mass,
                n=int(len(x)))


def _design(t, lam, om, mu):
    """Columns of the model for parameter arrays lam, om, mu (mu nan: no creep term), shape
    (P, len(t), 4); the creep column is zero where mu is nan."""
    e = np.exp(-lam[:, None] * t[None, :])
    creep = np.where(np.isnan(mu)[:, None], 0.0, np.exp(-np.nan_to_num(mu)[:, None] * t[None, :]))
    return np.stack([np.ones_like(e), e * np.cos(om[:, None] * t), e * np.sin(om[:, None] * t), creep], axis=2)


def _solve(t, y, lam, om, mu):
    """Least squares of y on the columns for every parameter set at once: (sse, coef)."""
    m = _design(t, lam, om, mu)
    g = np.einsum("pnk,pnl->pkl", m, m)
    b = np.einsum("pnk,n->pk", m, y)
    scale = np.sqrt(np.einsum("pkk->pk", g)) + 1e-300
    gs = g / scale[:, :, None] / scale[:, None, :] + 1e-10 * np.eye(4)
    c = np.linalg.solve(gs, (b / scale)[..., None])[..., 0] / scale
    sse = np.maximum((y @ y) - 2 * np.einsum("pk,pk->p", c, b) + np.einsum("pk,pkl,pl->p", c, g, c), 0.0)
    return sse, c


def _best(t, y, lams, oms, mus):
    """The best (sse, lam, om, mu, coef) over the grid lams x oms x mus (mu nan: no creep;
    a creep rate must stay below half of omega, slower than the oscillation)."""
    L, O, M = (a.ravel() for a in np.meshgrid(lams, oms, mus, indexing="ij"))
    keep = np.isnan(M) | (M <= 0.5 * O)
    L, O, M = L[keep], O[keep], M[keep]
    best = (np.inf, None, None, None, None)
    for k in range(0, len(L), 2000):
        sse, c = _solve(t, y, L[k:k + 2000], O[k:k + 2000], M[k:k + 2000])
        i = int(np.argmin(sse))
        if sse[i] < best[0]:
            best = (float(sse[i]), float(L[k + i]), float(O[k + i]), float(M[k + i]), c[i])
    return best


def _refine(t, y, lam, om, mu, rounds=6):
    d_om, d_lam = 0.3 * om, max(lam, 2e-3)
    creep = not np.isnan(mu)
    d_mu = max(mu, 2e-3) if creep else 0.0
    for _ in range(rounds):
        oms = np.linspace(max(om - d_om, 0.2 * om), om + d_om, 13)
        lams = np.linspace(max(lam - d_lam, 0.0), lam + d_lam, 13)
        mus = np.linspace(max(mu - d_mu, 1e-5), mu + d_mu, 9) if creep else np.array([np.nan])
        sse, lam, om, mu, coef = _best(t, y, lams, oms, mus)
        d_om, d_lam, d_mu = d_om / 3, d_lam / 3, d_mu / 3
    return sse, lam, om, mu, coef


def fit_damped(t, q):
    """Least-squares q = q0 + exp(-lambda s) (a cos(omega s) + b sin(omega s)) [+ B exp(-mu s)]
    over PERIODS_FITTED periods from the first trough of q (s = t - its time). The linear
    parameters (q0, a, b, B) are solved exactly for each (omega, lambda, mu), which are first
    searched on a grid over the whole run from t = 0, then refined on zooming grids within the
    window. The window starts at the first trough (the smallest q, smoothed over 5 samples,
    between a quarter and three quarters of the first estimate of the period), not at the
    release: a liquid loses only half a period of its largest swing there, while a drop that
    yields (the paper's model) first drops fast and then rings at its own period, which a fit
    from t = 0 mistakes for a heavily damped oscillation. The creep term B exp(-mu s)
    (mu < omega / 2) is a slow drift of the shape the drop oscillates about, which a drop that
    yields plastically shows and a liquid does not; it is kept only when it lowers the residual
    by more than a fifth. Returns a dict (None when the run has fewer than 20 samples or spans
    less than one fitted period)."""
    t = t - t[0]
    if len(t) < 20:
        return None
    span, step = t[-1], np.median(np.diff(t))
    oms = 2 * np.pi / np.geomspace(0.5 * span, 8 * step, 100)
    lams = np.concatenate([[0.0], np.geomspace(1e-4, 0.2, 30)])
    mus = np.concatenate([[np.nan], np.geomspace(1e-3, 0.2, 8)])
    smooth = np.convolve(q, np.ones(5) / 5, mode="same")
    _, lam, om, mu, _ = _best(t, q, lams, oms, mus)
    first = None
    # The first trough and the period found from the data after it, until they agree.
    for _ in range(4):
        period = 2 * np.pi / om
        near = np.flatnonzero((t >= 0.25 * period) & (t <= 0.75 * period) & (np.arange(len(t)) >= 2))
        trough = int(near[np.argmin(smooth[near])]) if len(near) else 0
        if trough == first:
            break
        first = trough
        s, qs = t[first:] - t[first], q[first:]
        if len(s) < 20:
            return None
        _, lam, om, mu, _ = _best(s, qs, lams, oms, mus)
    fits = []
    for m0 in (np.nan, mu if not np.isnan(mu) else 0.01):
        l, o, m = lam, om, m0
        for _ in range(2):
            n = max(20, int(np.searchsorted(s, PERIODS_FITTED * 2 * np.pi / o, "right")))
            sse, l, o, m, coef = _refine(s[:n], qs[:n], l, o, m)
        fits.append((sse, l, o, m, coef, n))
    simple, creep = fits
    # Compare on the same window (the simple fit's).
    n = simple[5]
    sse_creep_same, _ = _solve(s[:n], qs[:n], np.array([creep[1]]), np.array([creep[2]]), np.array([creep[3]]))
    sse, lam, om, mu, coef, n = creep if sse_creep_same[0] < 0.8 * simple[0] else simple
    if 2 * np.pi / om > s[-1]:
        return None
    return dict(omega=om, lam=lam, mu=None if np.isnan(mu) else mu, creep=float(coef[3]) if not np.isnan(mu) else 0.0,
                q0=float(coef[0]), amp=float(np.hypot(coef[1], coef[2])), start=float(t[first]),
                end=float(t[first] + s[n - 1]), points=int(n), rms=float(np.sqrt(sse / n)), coef=coef)


def model(fit, t):
    """The fitted q at times t after the first snapshot."""
    s = t - fit["start"]
    e = np.exp(-fit["lam"] * s)
    c = fit["coef"]
    creep = c[3] * np.exp(-fit["mu"] * s) if fit["mu"] is not None else 0.0
    return c[0] + e * (c[1] * np.cos(fit["omega"] * s) + c[2] * np.sin(fit["omega"] * s)) + creep


def q_rest(m):
    """Mean and spread of q over the last 25 % of the run (by time)."""
    late = m["t"] >= m["t"][0] + 0.75 * (m["t"][-1] - m["t"][0])
    return float(m["q"][late].mean()), float(m["q"][late].std())


def rest_state(mean, spread):
    if abs(mean) < Q_REST_MAX:
        return "round"
    return "stalls (at rest, not round)" if spread < 0.5 * abs(mean) else "still moving"


def crossing(out):
    """Fraction of the particles on the other side of the mid-plane at the end than at the
    start (sides by particle id), the particle count and the end time."""
    paths = snapshot_paths(out)
    first = fluid(read_snapshot(paths[0], ("id", "kind", "origin", "position")))
    last = fluid(read_snapshot(paths[-1], ("id", "kind", "origin", "position")))
    x0 = first["position"]
    # The line of the initial centres, from the drops of origin (0 and 1); the plane through
    # the pair's centroid perpendicular to it.
    c_a, c_b = x0[first["origin"] == 0].mean(axis=0), x0[first["origin"] == 1].mean(axis=0)
    axis = (c_b - c_a) / np.linalg.norm(c_b - c_a)
    side0 = dict(zip(first["id"], (x0 - x0.mean(axis=0)) @ axis > 0))
    x1 = last["position"]
    side1 = dict(zip(last["id"], (x1 - x1.mean(axis=0)) @ axis > 0))
    ids = [i for i in side0 if i in side1]
    crossed = sum(side0[i] != side1[i] for i in ids)
    depth = dict(zip(last["id"], np.abs((x1 - x1.mean(axis=0)) @ axis)))
    deep = sum(side0[i] != side1[i] and depth[i] > DEEP for i in ids)
    # The start's sides should be the drops of origin (the pair is tangent).
    mislabelled = int(sum(side0[i] != (o == 1) for i, o in zip(first["id"], first["origin"])))
    return crossed / len(ids), crossed, len(ids), float(last["time"]), mislabelled, deep


def kernel_neighbours(out):
    """Median number of neighbours within h of the bulk particles (at least 90 % of the 90th
    percentile of the counts, the bulk rule of dropmpi analyse) in the last snapshot."""
    s = fluid(read_snapshot(snapshot_paths(out)[-1], ("kind", "position")))
    h = float(s.get("h") or scene(out).get("material", {}).get("h", 2.5))
    x = s["position"]
    counts = np.zeros(len(x), dtype=int)
    for i in range(0, len(x), 400):
        d2 = ((x[i:i + 400, None, :] - x[None, :, :]) ** 2).sum(axis=2)
        counts[i:i + 400] = (d2 < h * h).sum(axis=1) - 1
    bulk = counts >= 0.9 * np.percentile(counts, 90)
    return float(np.median(counts[bulk]))


gamma_path = f"{root}/laplace/gamma.json"
if os.path.exists(gamma_path):
    gamma = json.load(open(gamma_path))["2.5,0.4"]
    gamma_said = f"the Laplace case's gamma {gamma:.2f} (h 2.5, T 0.4, `{gamma_path}`)"
else:
    gamma = GAMMA_DEFAULT
    gamma_said = f"gamma {gamma:.2f}: `{gamma_path}` is absent (run `scripts/validate.sh laplace`), so the value measured before is used"
    print(f"liquid: {gamma_path} is absent; using gamma {gamma:.2f}", file=sys.stderr)



def static_gamma(v):
    """The static (Laplace) gamma at h 2.5, T 0.4 of variant v: its own Laplace
    case (ROOT/laplace-v, scripts/validate.sh laplace) when it was run, else
    the paper model's, and which one it is."""
    own = f"{root}/laplace-{v}/gamma.json"
    if v != "paper" and os.path.exists(own):
        return json.load(open(own))["2.5,0.4"], f"its own Laplace gamma (`{own}`)"
    return gamma, "the paper model's Laplace gamma" if v != "paper" else "the Laplace gamma"


def psi4_median(out):
    """Bulk median |psi4| of the last snapshot (first shell within 1.2 spacings; the bulk
    rule of dropmpi analyse): a square lattice has |psi4| near 1 and |psi6| near 0, so a
    low |psi6| alone does not make a liquid."""
    s = fluid(read_snapshot(snapshot_paths(out)[-1], ("kind", "position", "density")))
    x, rho = s["position"], s["density"]
    h = float(scene(out).get("material", {}).get("h", 2.5))
    m = mass_of(out)
    shell = 1.2 * np.sqrt(m / rho)
    counts, psi = np.zeros(len(x), dtype=int), np.zeros(len(x))
    for i in range(0, len(x), 400):
        d = x[None, :, :] - x[i:i + 400, None, :]
        d2 = (d ** 2).sum(axis=2)
        counts[i:i + 400] = (d2 < h * h).sum(axis=1) - 1
        near = (d2 > 0) & (d2 < shell[i:i + 400, None] ** 2)
        z = np.exp(4j * np.arctan2(d[..., 1], d[..., 0])) * near
        psi[i:i + 400] = np.abs(z.sum(axis=1)) / np.maximum(near.sum(axis=1), 1)
    bulk = counts >= 0.9 * np.percentile(counts, 90)
    return float(np.median(psi[bulk]))


rows, detail, costs, summary, found = [], [], [], [], {}
detail_head = ["| variant | run | N | m | R | rho_c | period | lambda | 4 nu/R^2 | implied gamma | creep B (mu) | fit window (points) | fit rms / amplitude | q_rest (spread) |",
               "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
cost_head = ["| variant | run | fluid | steps | end t | loop s | job s | particle-steps/s | list entries per particle |",
             "|---|---|---|---|---|---|---|---|---|"]
for v in variants():
    base = f"{root}/liquid/{v}"
    res = found.setdefault(v, dict(runs={}))
    eta = None
    # --- mode 2 at three radii
    for name in RADII + (SMALL,):
        out = f"{base}/{name}"
        if not has_run(out):
            continue
        m = measure(out)
        eta = float(scene(out).get("viscosity", {}).get("shear", 0.0))
        fit = fit_damped(m["t"], m["q"])
        window = (m["t"] - m["t"][0] <= fit["end"]) & (m["t"] - m["t"][0] >= fit["start"]) if fit else m["t"] >= m["t"][0]
        R, rho = float(m["R"][window].mean()), float(m["rho"][window].mean())
        mean, spread = q_rest(m)
        late = m["t"] >= m["t"][0] + 0.75 * (m["t"][-1] - m["t"][0])
        r = dict(m=m, fit=fit, R=R, rho=rho, q_rest=mean, q_spread=spread, eta=eta,
                 R_late=float(m["R"][late].mean()), p_late=float(m["p"][late].mean()))
        if fit:
            omega0 = np.sqrt(fit["omega"] ** 2 + fit["lam"] ** 2)
            r.update(period=2 * np.pi / fit["omega"], implied=rho * R ** 3 * omega0 ** 2 / 6, lamb=4 * eta / rho / R ** 2)
        res["runs"][name] = r
        if fit:
            if fit["mu"] is None:
                creep = "none"
            elif fit["mu"] * (fit["end"] - fit["start"]) < 0.5:
                # Slower than the window: a linear drift of the offset, B mu per unit time.
                creep = f"drift {-fit['creep'] * fit['mu'] * 1000:+.4f} per 1000"
            else:
                creep = f"{fit['creep']:+.4f} ({fit['mu']:.2e})"
            detail.append(f"| {v} | {name} | {m['n']} | {m['mass']:g} | {R:.2f} | {rho:.4f} | {r['period']:.1f} | {fit['lam']:.2e} | "
                          f"{r['lamb']:.2e} | {r['implied']:.2f} | {creep} | {fit['start']:.0f}-{fit['end']:.0f} ({fit['points']}) | "
                          f"{fit['rms'] / max(fit['amp'], 1e-12):.3f} | {mean:+.4f} ({spread:.4f}) |")
        else:
            detail.append(f"| {v} | {name} | {m['n']} | {m['mass']:g} | {R:.2f} | {rho:.4f} | no fit | | | | | | | {mean:+.4f} ({spread:.4f}) |")
    runs = res["runs"]
    fitted = [n for n in RADII if n in runs and runs[n].get("fit")]
    g_static, g_which = static_gamma(v)
    if fitted:
        imp = [runs[n]["implied"] for n in fitted]
        errs = [g / g_static - 1 for g in imp]
        rows.append(dict(quantity=f"{v}: gamma implied by the mode-2 period (R " + ", ".join(f"{runs[n]['R']:.1f}" for n in fitted) + ")",
                         measured=", ".join(f"{g:.2f}" for g in imp),
                         target=f"static gamma {g_static:.2f} ({g_which}) +-{100 * GAMMA_TOL:.0f} %",
                         verdict=verdict(all(abs(e) <= GAMMA_TOL for e in errs)) + " (" + ", ".join(f"{100 * e:+.0f} %" for e in errs) + ")"))
        de = [runs[n]["fit"]["lam"] / runs[n]["lamb"] - 1 for n in fitted]
        rows.append(dict(quantity=f"{v}: mode-2 damping rate (R " + ", ".join(f"{runs[n]['R']:.1f}" for n in fitted) + ")",
                         measured=", ".join(f"{runs[n]['fit']['lam']:.2e}" for n in fitted),
                         target=f"4 nu / R^2 = " + ", ".join(f"{runs[n]['lamb']:.2e}" for n in fitted) + f" +-{100 * DAMP_TOL:.0f} %",
                         verdict=verdict(all(abs(e) <= DAMP_TOL for e in de)) + " (" + ", ".join(f"{100 * e:+.0f} %" for e in de) + ")"))
        if len(fitted) >= 2:
            Rs = np.array([runs[n]["R"] for n in fitted])
            Ps = np.array([runs[n]["period"] for n in fitted])
            x = float(np.polyfit(np.log(Rs), np.log(Ps), 1)[0])
            res["exponent"] = x
            rows.append(dict(quantity=f"{v}: period scaling T ~ R^x over R {Rs.min():.1f}-{Rs.max():.1f}", measured=f"x = {x:.2f}",
                             target="1.5 +-0.15 (capillary; an elastic disk gives 1)", verdict=verdict(abs(x - 1.5) <= 0.15)))
    elif any(n in runs for n in RADII):
        rows.append(dict(quantity=f"{v}: mode-2 period", measured="no oscillation fitted", target="a damped cosine", verdict="**miss**"))
    # The variant's own static gamma: centre pressure against 1/R over the drops at rest.
    rest = [n for n in RADII if n in runs]
    if len(rest) >= 2:
        inv = np.array([1 / runs[n]["R_late"] for n in rest])
        pc = np.array([runs[n]["p_late"] for n in rest])
        res["static"], res["p0"] = (float(c) for c in np.polyfit(inv, pc, 1))
        rows.append(dict(quantity=f"{v}: static gamma of its own drops (p_c against 1/R, last quarter, {len(rest)} radii)",
                         measured=f"{res['static']:.2f}", target=f"reported (the Laplace case's {gamma:.2f} is the paper model's)",
                         verdict="reported"))
    for name, label in ((MAIN, "stretch 1.05"), (SMALL, "stretch 1.02")):
        if name in runs:
            r = runs[name]
            state = rest_state(r["q_rest"], r["q_spread"])
            rows.append(dict(quantity=f"{v}: shape at rest after the {label}: q_rest (mean of the last 25 %, R {r['R']:.1f})",
                             measured=f"{r['q_rest']:+.4f} (spread {r['q_spread']:.4f}; {state})",
                             target=f"\\|q_rest\\| < {Q_REST_MAX} (a liquid drop ends round)", verdict=verdict(abs(r["q_rest"]) < Q_REST_MAX)))
    # --- psi6 of mode2-d36.1
    if MAIN in runs:
        a, why = analysis_of(f"{base}/{MAIN}")
        if a is not None:
            series = [(sn["time"], sn["main"]["psi6_median"]) for sn in a["snapshots"] if sn.get("main") and sn["main"].get("psi6_median") is not None]
            res["psi6"] = (a["order"]["psi6_median_first"], a["order"]["psi6_median_last"])
            res["psi6_series"] = series
            rows.append(dict(quantity=f"{v}: bulk median \\|psi6\\| of the relaxed drop (first snapshot of {MAIN})",
                             measured=f"{res['psi6'][0]:.3f}",
                             target="reported: the relaxed drop is still near its square build lattice (\\|psi6\\| near 0)", verdict="reported"))
            rows.append(dict(quantity=f"{v}: bulk median \\|psi6\\| at the end of {MAIN} (t {a['run']['end_time']:.0f})",
                             measured=f"{res['psi6'][1]:.3f}", target=f"< {PSI6_MAX} (a liquid; a hexagonal crystal is near 1)",
                             verdict=verdict(res["psi6"][1] < PSI6_MAX)))
            res["psi4"] = psi4_median(f"{base}/{MAIN}")
            rows.append(dict(quantity=f"{v}: bulk median \\|psi4\\| at the end of {MAIN}",
                             measured=f"{res['psi4']:.3f}", target=f"< {PSI6_MAX} (not a square crystal either: a square lattice is near 1)",
                             verdict=verdict(res["psi4"] < PSI6_MAX)))
        else:
            rows.append(dict(quantity=f"{v}: bulk median \\|psi6\\|", measured=f"dropmpi analyse refused: {why}", target=f"< {PSI6_MAX}", verdict="**miss**"))
    # --- psi6 at rest under the impact scene's dissipation
    if has_run(f"{base}/{REST_IMPACT}"):
        a, why = analysis_of(f"{base}/{REST_IMPACT}")
        if a is not None:
            res["psi6_impact"] = a["order"]["psi6_median_last"]
            rows.append(dict(quantity=f"{v}: bulk median \\|psi6\\| at rest with the impact's dissipation (beta 1, eta 0.04; {REST_IMPACT}, t {a['run']['end_time']:.0f})",
                             measured=f"{res['psi6_impact']:.3f}", target=f"< {PSI6_MAX}",
                             verdict=verdict(res["psi6_impact"] < PSI6_MAX)))
    # --- coalescence
    out = f"{base}/{COAL}"
    if has_run(out):
        frac, crossed, n, t_end, mislabelled, deep = crossing(out)
        res["cross"] = frac
        a, _ = analysis_of(out)
        res["coal_psi6"] = a["order"]["psi6_median_last"] if a else None
        short = f" (the run ends at t {t_end:.0f}, not 500)" if t_end < 499.5 else ""
        rows.append(dict(quantity=f"{v}: coalescence interdiffusion: particles across the mid-plane at t {t_end:.0f}{short}",
                         measured=f"{crossed} of {n} ({100 * frac:.1f} %); {deep} deeper than {DEEP:g}",
                         target=f">= {100 * CROSS_MIN:.0f} % (visible mixing; a merged drop that does not mix: about 3 %, its interface row)",
                         verdict=verdict(frac >= CROSS_MIN)))
        if mislabelled:
            print(f"liquid: {out}: {mislabelled} particles start on the other drop's side of the mid-plane", file=sys.stderr)
    # --- cost
    names = [n for n in RADII + (SMALL, COAL) if os.path.exists(f"{base}/{n}.log")]
    ps = pairs = secs = job = 0.0
    for name in names:
        c = run_cost(f"{base}/{name}")
        if c["steps"] is None:
            costs.append(f"| {v} | {name} | {c['fluid']} | - | - | - | {c['seconds'] or 0:.0f} | {(c['log_error'] or 'no end line')[:150]} | |")
            job += c["seconds"] or 0.0
            continue
        entries = c["pairs_per_s"] / c["particle_steps_per_s"] if c["particle_steps_per_s"] else float("nan")
        costs.append(f"| {v} | {name} | {c['fluid']} | {c['steps']} | {c['end']:.0f} | {c['loop_seconds']:.1f} | {c['seconds'] or 0:.0f} | "
                     f"{c['particle_steps_per_s']:.3e} | {entries:.0f} |")
        ps += c["fluid"] * c["steps"]
        pairs += c["pairs_per_s"] * c["loop_seconds"]
        secs += c["loop_seconds"]
        job += c["seconds"] or 0.0
    if names and not runs and not has_run(f"{base}/{COAL}"):
        why = next((run_cost(f"{base}/{n}")["log_error"] for n in names if run_cost(f"{base}/{n}")["log_error"]), None)
        rows.append(dict(quantity=f"{v}: runs", measured=(why or "no run finished")[:200], target="the runs finish",
                         verdict="**miss**"))
    if secs > 0:
        kn = kernel_neighbours(f"{base}/{MAIN}") if MAIN in runs else float("nan")
        res["cost"] = dict(rate=ps / secs, entries=pairs / ps, within_h=kn, job=job)
        rows.append(dict(quantity=f"{v}: cost (its {len(names)} runs on 2 ranks)",
                         measured=f"{ps / secs:.2e} particle-steps/s; {pairs / ps:.0f} list entries per particle (r < H + skin), "
                                  f"{kn:.0f} within h (bulk, {MAIN}); {job / 60:.1f} min wall-clock",
                         target="reported", verdict="reported"))

if not found:
    sys.exit(f"liquid: no variant directory under {root}/liquid (scripts/validate.sh liquid makes them)")


# --- the shipped impact at its end (scripts/validate.sh impact, D 79.2)
impact_out = f"{root}/impact/d79.2"
if os.path.isfile(f"{impact_out}/scene.toml"):
    a, why = analysis_of(impact_out)
    sc = scene(impact_out)
    pn = sc.get("pair_noise")
    impact_model = (f"{sc.get('material', {}).get('kernel', 'lucy')} kernel, "
             + (f"pair noise k T_n {pn['temperature']:g}, friction {pn.get('friction', 0.1):g}" if pn else "no pair noise"))
    if a is not None and a["order"]["psi6_median_last"] is not None:
        last = a["order"]["psi6_median_last"]
        rows.append(dict(quantity=f"input/impact.toml (D 79.2, {impact_model}): bulk median \\|psi6\\| of the main drop at the end",
                         measured=f"{last:.3f} (first snapshot {a['order']['psi6_median_first']:.3f})",
                         target=f"< {PSI6_MAX}", verdict=verdict(last < PSI6_MAX)))
    else:
        rows.append(dict(quantity=f"input/impact.toml (D 79.2, {impact_model}): bulk median \\|psi6\\| at the end",
                         measured=f"no analysis: {why}", target=f"< {PSI6_MAX}", verdict="**miss**"))

# --- defaults by measurement: which variants reach every target, the cheapest of them,
# and whether it is the one input/impact.toml ships with.
def impact_variant():
    """The variant whose keys input/impact.toml has (its kernel, mass and [pair_noise])."""
    import tomllib
    impact = tomllib.load(open(os.path.join(REPO, "input", "impact.toml"), "rb"))
    noise = impact.get("pair_noise", {})
    want = {"material.kernel": impact.get("material", {}).get("kernel", "lucy"),
            "pair_noise.temperature": noise.get("temperature"), "pair_noise.friction": noise.get("friction") if noise else None,
            "shifting": "shifting" in impact}
    for v in found:
        sc = scene(f"{root}/liquid/{v}/{MAIN}") if has_run(f"{root}/liquid/{v}/{MAIN}") else {}
        pn = sc.get("pair_noise", {})
        got = {"material.kernel": sc.get("material", {}).get("kernel", "lucy"),
               "pair_noise.temperature": pn.get("temperature"), "pair_noise.friction": pn.get("friction") if pn else None,
               "shifting": "shifting" in sc}
        if sc and float(sc.get("material", {}).get("mass", 1.0)) == float(impact.get("material", {}).get("mass", 1.0)) and got == want:
            return v
    return None


# The targets (psi6 at rest, implied gamma, damping, q at rest after 1.05,
# interdiffusion) and psi4 (a square crystal is no liquid either); the period
# exponent and the 1.02 stretch are diagnostics beside them.
TARGETS = ("gamma implied", "damping rate", "after the stretch 1.05", "psi6\\| at the end", "psi6\\| at rest with the impact", "psi4", "interdiffusion")
complete = {}
for v in found:
    judged = [r for r in rows if r["quantity"].startswith(f"{v}:") and not r["verdict"].startswith("reported")
              and any(t in r["quantity"] for t in TARGETS)]
    complete[v] = (len(judged), sum(1 for r in judged if r["verdict"].startswith("pass")))
full = [v for v, (n, k) in complete.items() if n and n == k]
cost_of = {v: found[v].get("cost", {}).get("entries", float("nan")) for v in found}
shipped = impact_variant()
ranking = ", ".join(f"{v} {k} of {n}" for v, (n, k) in complete.items())
if full:
    # Cost: list entries per particle-step (the work), then the measured rate (noisy on a shared machine).
    cheapest = min(full, key=lambda v: (round(cost_of[v]), -found[v].get("cost", {}).get("rate", 0.0)))
    choice = f"every target: {', '.join(full)}; the cheapest (list entries per particle-step) is {cheapest}"
else:
    top = max(complete[v][1] / max(complete[v][0], 1) for v in complete)
    best = [v for v in complete if complete[v][1] / max(complete[v][0], 1) == top]
    cheapest = None
    choice = "no variant reaches every target; the most passes: " + ", ".join(f"{v} ({complete[v][1]} of {complete[v][0]})" for v in best)
rows.append(dict(quantity="defaults by measurement: the variant input/impact.toml ships with",
                 measured=f"{shipped or 'none of the variants measured here'}; passes per variant: {ranking}; {choice}",
                 target="the cheapest variant that reaches every target above (gamma, damping, q after 1.05, psi6, psi4, interdiffusion)",
                 verdict=verdict(shipped is not None and (shipped == cheapest or (cheapest is None and shipped in complete
                                 and complete[shipped][1] == max(k for _, k in complete.values()))))))

# --- figure: q(t) per variant (rows) and radius (columns), then |psi6| and crossing per variant
vs = list(found)
fig = plt.figure(figsize=(12, 2.1 * len(vs) + 3.0))
grid = fig.add_gridspec(len(vs) + 1, 3, height_ratios=[1] * len(vs) + [1.25])
for i, v in enumerate(vs):
    for j, name in enumerate(RADII):
        ax = fig.add_subplot(grid[i, j])
        r = found[v]["runs"].get(name)
        if r is not None:
            m = r["m"]
            ax.plot(m["t"], m["q"], lw=0.8, color="C0", label="q, stretch 1.05")
            if r["fit"]:
                tt = np.linspace(r["fit"]["start"], r["fit"]["end"], 400)
                ax.plot(tt + m["t"][0], model(r["fit"], tt), "--", lw=0.9, color="C3", label="damped-cosine fit")
                ax.text(0.98, 0.95, f"T {r['period']:.0f}, gamma {r['implied']:.2f}\nlambda/(4nu/R^2) {r['fit']['lam'] / r['lamb']:.2f}\n"
                        f"q_rest {r['q_rest']:+.4f}", transform=ax.transAxes, ha="right", va="top", fontsize=7.5,
                        bbox=dict(fc="white", ec="0.8", alpha=0.85))
            if name == MAIN and SMALL in found[v]["runs"]:
                s = found[v]["runs"][SMALL]
                ax.plot(s["m"]["t"], s["m"]["q"], lw=0.7, color="0.5", label="stretch 1.02")
            ax.axhspan(-Q_REST_MAX, Q_REST_MAX, color="C2", alpha=0.2, lw=0)
            ax.axhline(0, color="k", lw=0.4)
        else:
            ax.text(0.5, 0.5, "not run", transform=ax.transAxes, ha="center", va="center", color="0.5")
        ax.set_ylim(-0.06, 0.105)
        ax.tick_params(labelsize=7.5)
        if j == 0:
            ax.set_ylabel(f"{v}\nq", fontsize=9)
        if i == 0:
            R = r["R"] if r is not None else None
            ax.set_title(f"{name}" + (f" (R {R:.1f})" if R else ""), fontsize=9)
        if i == len(vs) - 1:
            ax.set_xlabel("time (reduced)", fontsize=8)
        if i == 0 and j == 1:
            ax.legend(fontsize=7, loc="lower right")
ax = fig.add_subplot(grid[len(vs), 0:2])
xs = np.arange(len(vs))
first = [found[v].get("psi6", (np.nan, np.nan))[0] for v in vs]
last = [found[v].get("psi6", (np.nan, np.nan))[1] for v in vs]
coal = [found[v].get("coal_psi6") or np.nan for v in vs]
ax.bar(xs - 0.27, first, 0.27, label=f"relaxed drop ({MAIN}, t 0)", color="0.7")
ax.bar(xs, last, 0.27, label=f"end of {MAIN}", color="C0")
ax.bar(xs + 0.27, coal, 0.27, label="end of coalescence", color="C1")
ax.axhline(PSI6_MAX, color="C3", ls="--", lw=0.9, label=f"liquid below {PSI6_MAX}")
ax.axhline(0.35, color="0.4", ls=":", lw=0.9, label="random positions 0.35")
ax.set_xticks(xs, vs, fontsize=8)
ax.set_xlim(-0.6, max(len(vs), 3) - 0.4)
ax.set_ylim(0, 1.05)
ax.set_ylabel("bulk median |psi6|", fontsize=9)
ax.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.14))
ax.set_title("hexagonal order of the main drop", fontsize=9)
ax = fig.add_subplot(grid[len(vs), 2])
cross = [100 * found[v].get("cross", np.nan) for v in vs]
ax.bar(xs, cross, 0.5, color="C1")
ax.axhline(100 * CROSS_MIN, color="C3", ls="--", lw=0.9, label=f"pass: {100 * CROSS_MIN:.0f} %")
for x_, c_ in zip(xs, cross):
    if np.isfinite(c_):
        ax.text(x_, c_, f"{c_:.1f} %", ha="center", va="bottom", fontsize=7.5)
ax.set_xticks(xs, vs, fontsize=8, rotation=20)
ax.set_xlim(-0.6, max(len(vs), 3) - 0.4)
ax.set_ylim(0, max(10, np.nanmax(cross + [0]) * 1.25))
ax.set_ylabel("crossed mid-plane (%)", fontsize=9)
ax.set_title("coalescence interdiffusion at t 500", fontsize=9)
ax.legend(fontsize=7)
fig.suptitle("A liquid, not a polycrystal: mode-2 q(t) of a drop stretched 5 % (green band: |q| < 0.003), order and mixing",
             fontsize=10)
fig.tight_layout(rect=(0, 0, 1, 0.975))
fig.savefig(figure_path("liquid.png"), dpi=100)

# --- words
for v in vs:
    res, runs = found[v], found[v]["runs"]
    said = []
    if any(runs.get(n, {}).get("fit") for n in RADII):
        said.append("implied gamma " + ", ".join(f"{runs[n]['implied']:.2f}" for n in RADII if runs.get(n, {}).get("fit")) +
                    f" against {gamma:.2f}")
        said.append("damping " + ", ".join(f"{runs[n]['fit']['lam'] / runs[n]['lamb']:.2f}" for n in RADII if runs.get(n, {}).get("fit")) +
                    " x 4 nu/R^2")
    if MAIN in runs:
        said.append(f"q_rest {runs[MAIN]['q_rest']:+.4f} ({rest_state(runs[MAIN]['q_rest'], runs[MAIN]['q_spread'])})")
    if SMALL in runs:
        said.append(f"{runs[SMALL]['q_rest']:+.4f} after 1.02")
    if "psi6" in res:
        said.append(f"\\|psi6\\| {res['psi6'][0]:.2f} -> {res['psi6'][1]:.2f}")
    if "cross" in res:
        said.append(f"{100 * res['cross']:.1f} % crossed in coalescence")
    summary.append(f"{v}: " + ("; ".join(said) if said else "no run finished (the runs' logs say why)"))
text = (f"`input/validate/liquid.toml`: a relaxed 2D drop (T 0.4, h 2.5, isothermal), stretched along x keeping its area, "
        f"shear viscosity eta = {eta if eta is not None else 0.5} the only dissipation, adaptive dt capped at 0.05; diameters 25.5, 36.1 "
        "and 51.1 (N = 804, 1592, 3196 at m = 1) stretched 1.05, and 36.1 stretched 1.02. Coalescence: "
        "`input/validate/liquid-coalescence.toml`, `input/coalescence.toml` made isothermal ([pair_noise] needs [thermostat]; "
        "beta 1, no conduction) to t = 500. Each variant adds its `--set` keys to every run (`scripts/validate.sh`, `case_liquid`). "
        f"Gamma targets use {gamma_said}. The period and damping come from a least-squares damped cosine over "
        f"{PERIODS_FITTED} periods from the first trough of q, with a slow creep of the offset where it fits much better "
        "(`fit_damped` in `scripts/validate/liquid.py`; the window and the creep are in the table); "
        "omega0^2 = omega^2 + lambda^2 gives gamma = "
        "rho R^3 omega0^2 / 6 (2D, n = 2). An elastic disk would ring with a period proportional to R instead of R^1.5, i.e. "
        "with an implied gamma growing with R. The relaxed drop's \\|psi6\\| is that of a drop relaxed from a square lattice: low there "
        "does not mean liquid; the end value is the measure. Interdiffusion: particles on the other side of the mid-plane at "
        f"the end than at the start; the {100 * CROSS_MIN:.0f} % threshold is three times what the interface row of a drop that "
        "does not mix gives, an r.m.s. diffusive displacement of five neighbour distances (CROSS_MIN in the script).\n\n" + "\n".join(detail_head + detail) +
        "\n\nChoosing the impact's variant: no variant reaches every target, so the row 'defaults by measurement' is judged "
        "against the variants with the most passes. The pair-noise friction is a viscosity (about 0.8 gamma, docs/model.md "
        "§11): a variant that passes more rows with friction 0.1 adds about twice water's viscosity to the impact, "
        "which its own damping rows show; the shipped variant is the weakest noise that stays liquid with the impact's "
        "dissipation at friction 0.02.\n\nCost per run (2 ranks; loop seconds and rates from each log's end line, job seconds from `<run>.cost.json`; "
        "list entries per particle: neighbour-list entries visited per particle-step, r < H plus the skin):\n\n" +
        "\n".join(cost_head + costs))
write_results(root, "liquid", "A liquid, not a polycrystal (issue 13)", rows, text, ["liquid.png"], summary="; ".join(summary) if len(summary) == 1 else " | ".join(summary))
