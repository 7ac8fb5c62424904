#!/usr/bin/env python3
"""Accuracy against cost (issue: "show what accuracy costs in time"), and the
convergence reruns. Writes docs/accuracy-cost.md (argv[2]), its Pareto figure
and out/validate/accuracy/results.json (convergence rows for validation.md).

Each run of validate.sh's accuracy case changes one setting of a shipped scene:
  coalescence (reduced units): the mean interval of KE maxima 1-4 (half the
    oscillation period), made dimensionless with the capillary time
    sqrt(rho R^3 / gamma(h)), gamma from the Laplace case, R the merged drop's
    radius at its final centre density;
  impact to 15 ms (physical units through [units]): the main drop's maximum
    spread and its time, from `dropmpi analyse` (docs/analysis.md; their precision
    is the snapshot interval, listed).
Errors are against the most expensive setting of each series (the finest
resolution), which is named: no analytic answer exists for either quantity
(the paper's 54 and 8.4 ms are shown beside, not used as the reference).
Cost: seconds of the time loop (run log; start-up and relaxation excluded,
they are listed apart) x ranks = core-seconds, per simulated time unit.

usage: scripts/validate/accuracy.py ROOT PAGE   (scripts/validate.sh accuracy: ROOT
       out/validate, PAGE docs/accuracy-cost.md)

Needs numpy, h5py, matplotlib (scripts/prelude.sh makes .venv) and a dropmpi binary with
`analyse`.
"""
import json
import os
import sys

import matplotlib
import matplotlib.ticker
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from common import analysis_of, carried_blocks, centre_radius, figure_path, ke_maxima, log_facts, run_cost, write_results  # noqa: E402
from droptools.diagnostics import load_diagnostics  # noqa: E402
from droptools.snapshots import fluid, read_snapshot, snapshot_paths  # noqa: E402

root, page = sys.argv[1], sys.argv[2]
base = f"{root}/accuracy"
# The Laplace case's gamma(h, T): without it (laplace not run yet) the coalescence
# intervals are not made dimensionless.
GAMMA_JSON = f"{root}/laplace/gamma.json"
gammas = json.load(open(GAMMA_JSON)) if os.path.exists(GAMMA_JSON) else {}

# name, what changes, resolution (drop diameter), h, dt label
COALESCENCE = [
    ("coal-d14.0", "D 14.0", 14.0, 2.5, "fixed 0.01"),
    ("coal-d19.8", "D 19.8 (shipped)", 19.8, 2.5, "fixed 0.01"),
    ("coal-d28.0", "D 28.0", 28.0, 2.5, "fixed 0.01"),
    ("coal-d39.6", "D 39.6 (reference)", 39.6, 2.5, "fixed 0.01"),
    ("coal-h3.0", "h 3.0", 19.8, 3.0, "fixed 0.01"),
    ("coal-dt0.02", "dt 0.02", 19.8, 2.5, "fixed 0.02"),
    ("coal-dt0.005", "dt 0.005 (dt/2)", 19.8, 2.5, "fixed 0.005"),
    ("coal-adaptive", "adaptive dt", 19.8, 2.5, "adaptive"),
]
IMPACT = [
    ("imp-d19.8", "D 19.8 (paper's size)", 19.8, 2.5, "adaptive, cap 0.05"),
    ("imp-d39.6", "D 39.6", 39.6, 2.5, "adaptive, cap 0.05"),
    ("imp-d56.0", "D 56.0", 56.0, 2.5, "adaptive, cap 0.05"),
    ("imp-d79.2", "D 79.2 (shipped)", 79.2, 2.5, "adaptive, cap 0.05"),
    ("imp-d112.0", "D 112 (reference)", 112.0, 2.5, "adaptive, cap 0.05"),
    ("imp-h3.0", "h 3.0", 79.2, 3.0, "adaptive, cap 0.05"),
    ("imp-fixed0.05", "fixed dt 0.05", 79.2, 2.5, "fixed 0.05"),
    ("imp-fixed0.025", "fixed dt 0.025 (dt/2)", 79.2, 2.5, "fixed 0.025"),
    ("imp-uncapped", "adaptive, no cap", 79.2, 2.5, "adaptive, no cap"),
]
REF_C, BASE_C, REF_I, BASE_I = "coal-d39.6", "coal-d19.8", "imp-d112.0", "imp-d79.2"
TABLE1_FIRST = (32, 90, 146, 203)  # the paper's Table 1, KE maxima 1-4
PAPER_SPREAD_MS = 8.4  # the paper's time of maximum spread (Fig. 13)
MIN_SNAPSHOTS = 10  # fewer give no events worth the name
# The first four KE maxima (two periods): later ones blur as the oscillation
# decays into coupled modes, at a rate that differs with resolution.
MAXIMA = 4


def h_over_spacing(h, rho):
    # The relaxed liquid's mean spacing is rho^(-1/2) in 2D (m = 1).
    return h * np.sqrt(rho)


def coalescence(name, dia, h):
    out = f"{base}/{name}"
    cost = run_cost(out)
    r = dict(cost, name=name)
    if cost["end"] is None and not cost["log_error"]:
        r["log_error"] = "the log has no end line: the run did not finish"
    if r["log_error"]:
        return r
    d = load_diagnostics(out)
    # The period grows as D^1.5: so do the window that singles out a maximum
    # and the start-up time skipped (common.ke_maxima's 15 and 5 at D 19.8).
    scale = (dia / 19.8) ** 1.5
    peaks = ke_maxima(d["time"], d["kinetic_energy"], window=15.0 * scale, after=5.0 * scale)
    last = fluid(read_snapshot(snapshot_paths(out)[-1]))
    _, R, rho_c = centre_radius(last["position"], last["density"])
    # Energy mode: the surface energy freed by the merger heats the drop,
    # more for a smaller drop (gamma falls as T rises).
    r["t_end"] = float(last["temperature"].mean())
    gamma = gammas.get(f"{h:.1f},0.4")
    r.update(peaks=peaks, R=R, rho=rho_c, gamma=gamma, spacing_ratio=h_over_spacing(h, rho_c),
             per_unit=cost["loop_seconds"] * cost["ranks"] / cost["end"])
    if len(peaks) >= MAXIMA and gamma is not None:
        r["interval"] = float(np.diff(peaks[:MAXIMA]).mean())
        r["dimensionless"] = r["interval"] / np.sqrt(rho_c * R ** 3 / gamma)
    return r


def impact(name, dia, h):
    out = f"{base}/{name}"
    cost = run_cost(out)
    r = dict(cost, name=name)
    if cost["end"] is None and not cost["log_error"]:
        r["log_error"] = "the log has no end line: the run did not finish"
    if r["log_error"]:
        return r
    a, err = analysis_of(out)
    if a is None:
        r["log_error"] = "analysis refused: " + err
        return r
    run, m = a["run"], a["main_drop"]
    if run["snapshots"] < MIN_SNAPSHOTS:
        r["log_error"] = f"only {run['snapshots']} snapshots: too few for the events (scripts/validate.sh writes them through the impact)"
        return r
    end_ms, ms_per_unit = run["end_ms"], run["units"]["time_s"] * 1e3
    # The model's liquid density at the run's temperature (its log).
    rho = log_facts(out)["liquid_density"]
    r.update(spacing_ratio=h_over_spacing(h, rho) if rho else float("nan"), per_unit=cost["loop_seconds"] * cost["ranks"] / end_ms,
             end_ms=end_ms, reduced_per_ms=1 / ms_per_unit, interval_ms=(run["snapshot_interval"] or float("nan")) * ms_per_unit,
             snapshots=run["snapshots"])
    last = a["snapshots"][-1]["main"]
    r["spread_end"] = last["spread"] * run["units"]["length_m"] * 1e3 if last else float("nan")
    # A maximum in the last snapshot is a film still spreading, not a maximum.
    if m["max_spread_time"] is not None and run["first_contact_time"] + m["max_spread_time"] < run["end_time"] - 0.5 * (run["snapshot_interval"] or 0):
        r["t_max"], r["spread_max"] = m["max_spread_ms"], m["max_spread_mm"]
    return r


coal = {n: dict(coalescence(n, d, h), what=w, dia=d, h=h, dt=t) for n, w, d, h, t in COALESCENCE if os.path.exists(f"{base}/{n}.log")}
imp = {n: dict(impact(n, d, h), what=w, dia=d, h=h, dt=t) for n, w, d, h, t in IMPACT if os.path.exists(f"{base}/{n}.log")}
ref_c = coal.get(REF_C, {}).get("dimensionless")
ref_i = imp.get(REF_I, {})
for r in coal.values():
    if "dimensionless" in r and ref_c:
        r["error"] = abs(r["dimensionless"] / ref_c - 1)
for r in imp.values():
    if "t_max" in r and "t_max" in ref_i:
        r["err_spread"] = abs(r["spread_max"] / ref_i["spread_max"] - 1)
        r["err_time"] = abs(r["t_max"] / ref_i["t_max"] - 1)
        r["error"] = max(r["err_spread"], r["err_time"])


def pct(v):
    return "-" if v is None else f"{100 * v:.2f} %"


def stopped(r):
    return r.get("log_error")


def recommend(table, ref, limit):
    ok = [r for n, r in table.items() if n != ref and r.get("error") is not None and r["error"] <= limit]
    if not ok:
        return None
    return min(ok, key=lambda r: r["per_unit"])


lines = ["# Accuracy against cost", "",
         "Generated by `scripts/validate.sh accuracy` (analysis `scripts/validate/accuracy.py`); every number below comes "
         "from that run on this machine (2 cores, `mpirun -n 2`; timings from one run each on a shared VM, so read them "
         "to about 10 %). Each row changes one setting of a shipped scene.", "",
         "- **Coalescence** (`input/coalescence.toml`, reduced units, energy mode, beta only): the mean interval of "
         "kinetic-energy maxima 1-4 (half the mode-2 period; later maxima blur as the oscillation decays), divided by the capillary time sqrt(rho R^3 / gamma(h)) "
         "with the Laplace gamma of that h (docs/validation.md) and the merged drop's R and centre density. The error is "
         f"against the finest drop ({REF_C}).",
         "- **Impact** (`input/impact.toml` to 15 ms, physical units through `[units]`: every row is the same 2.8 mm "
         "water drop at 0.8 m/s): the maximum spread diameter and its time. The error is the larger of the two, "
         f"against the finest drop ({REF_I}).",
         "- **Cost**: wall-clock seconds of the time loop (from the run's log; start-up and relaxation excluded) and "
         "core-seconds (that x 2 ranks) per simulated time unit (coalescence) or per simulated ms (impact); the "
         "last column is the whole job's wall-clock, start-up and relaxation included.",
         "- Resolution is the drop's diameter D in lattice units at spacing 0.8 (particles per diameter D / 0.8 "
         "before relaxation); h / spacing uses the relaxed spacing rho^(-1/2); dt in reduced time units.", ""]

lines += ["## Coalescence", "",
          "| setting | fluid particles | D / 0.8 | h / spacing | dt | KE maxima found | mean interval 1-4 | interval / t_cap | error | mean T at the end | wall-clock s per time unit | core-s per time unit | job wall-clock (s) |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
for r in coal.values():
    if stopped(r):
        lines.append(f"| {r['what']} | {r.get('fluid') or '-'} | {r['dia'] / 0.8:.1f} | - | {r['dt']} | {stopped(r)[:120]} | - | - | - | - | - | - | {r.get('seconds') or '-'} |")
        continue
    pk = ", ".join(f"{p:.0f}" for p in r["peaks"])
    lines.append(f"| {r['what']} | {r['fluid']} | {r['dia'] / 0.8:.1f} | {r['spacing_ratio']:.2f} | {r['dt']} | {pk} | "
                 f"{r.get('interval', float('nan')):.1f} | {r.get('dimensionless', float('nan')):.4f} | "
                 f"{'reference' if r['name'] == REF_C else pct(r.get('error'))} | {r['t_end']:.3f} | {r['per_unit'] / r['ranks']:.4f} | {r['per_unit']:.3f} | {r['seconds']:.0f} |")
if not gammas:
    lines += ["", f"No `{GAMMA_JSON}`: run `scripts/validate.sh laplace` first, then `REUSE=1 scripts/validate.sh accuracy`, "
              "for the intervals over the capillary time."]
lines += ["", f"The paper's Table 1 gives maxima {', '.join(str(t) for t in TABLE1_FIRST)} (mean interval "
          f"{np.diff(TABLE1_FIRST).mean():.0f} over these {len(TABLE1_FIRST)}) at its resolution (our D 19.8 row)."]

lines += ["", "## Impact (0.8 m/s, to 15 ms)", "",
          "| setting | fluid particles | D / 0.8 | h / spacing | dt | snapshot interval (ms) | max spread (mm) | at (ms) | spread error | time error | spread at 15 ms (mm) | wall-clock s per ms | core-s per ms | job wall-clock (s) |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
for r in imp.values():
    if stopped(r):
        msg = stopped(r)
        msg = ("stopped: " + msg.replace("error: ", "")) if msg.startswith("error:") else msg
        lines.append(f"| {r['what']} | {r.get('fluid') or '-'} | {r['dia'] / 0.8:.1f} | - | {r['dt']} | - | {msg[:140]} | - | - | - | - | - | - | {r.get('seconds') or '-'} |")
        continue
    if "t_max" not in r:
        lines.append(f"| {r['what']} | {r['fluid']} | {r['dia'] / 0.8:.1f} | {r['spacing_ratio']:.2f} | {r['dt']} | {r['interval_ms']:.3f} | no recoil of 5 % before the end (still spreading) | - | - | - | {r['spread_end']:.2f} | {r['per_unit'] / r['ranks']:.2f} | {r['per_unit']:.2f} | {r['seconds']:.0f} |")
        continue
    isref = r["name"] == REF_I
    lines.append(f"| {r['what']} | {r['fluid']} | {r['dia'] / 0.8:.1f} | {r['spacing_ratio']:.2f} | {r['dt']} | {r['interval_ms']:.3f} | {r['spread_max']:.2f} | {r['t_max']:.2f} | "
                 f"{'reference' if isref else pct(r.get('err_spread'))} | {'reference' if isref else pct(r.get('err_time'))} | {r['spread_end']:.2f} | {r['per_unit'] / r['ranks']:.2f} | {r['per_unit']:.2f} | {r['seconds']:.0f} |")
lines += ["", f"The paper's maximum spread is at {PAPER_SPREAD_MS} ms (its resolution is our D 19.8 row). The events' "
          "precision is the snapshot interval (its column): a time error below it is not resolved."]

# Pareto plot.
fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
for ax, table, ref, unit in ((axes[0], coal, REF_C, "core-s per reduced time unit"), (axes[1], imp, REF_I, "core-s per simulated ms")):
    pts = [(r["per_unit"], r["error"], r["what"]) for n, r in table.items() if n != ref and r.get("error") is not None]
    for c, e, w in pts:
        ax.loglog(c, max(e, 1e-4), "o", color="C0")
        ax.annotate(w, (c, max(e, 1e-4)), fontsize=7, xytext=(3, 3), textcoords="offset points")
    front, best = [], np.inf
    for c, e, w in sorted(pts):
        if e < best:
            front.append((c, max(e, 1e-4)))
            best = e
    if front:
        ax.loglog(*zip(*front), "-", color="C1", lw=1, label="Pareto front")
    for lim in (0.05, 0.01):
        ax.axhline(lim, color="k", lw=0.4, ls=":")
    if ref in table and "per_unit" in table[ref]:
        ax.axvline(table[ref]["per_unit"], color="C2", lw=0.6, ls="--", label="reference's cost")
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel(unit)
    ax.set_ylabel("error against the reference")
    ax.legend(fontsize=7)
axes[0].set_title("Coalescence: interval / capillary time")
axes[1].set_title("Impact: max spread and its time (larger)")
fig.tight_layout()
fig.savefig(figure_path("accuracy-cost.png"), dpi=110)
lines += ["", "## Error against cost", "", "![accuracy-cost.png](figures/validation/accuracy-cost.png)", "",
          "Dotted lines: 5 % and 1 %. The reference itself is not plotted (its error is zero by definition).", ""]

lines += ["## Recommendation", ""]
for label, table, ref, unit in (("Coalescence", coal, REF_C, "core-s per time unit"), ("Impact", imp, REF_I, "core-s per ms")):
    for lim in (0.05, 0.01):
        r = recommend(table, ref, lim)
        if r is None:
            lines.append(f"- {label}, within {100 * lim:.0f} %: no setting cheaper than the reference is; a finer reference would be "
                         "needed to say what is.")
        else:
            lines.append(f"- {label}, within {100 * lim:.0f} %: **{r['what']}** ({pct(r['error'])}, {r['per_unit']:.3f} {unit}).")
lines.append("")

# Convergence: dt/2 and one finer level against the shipped setting.
rows, conv = [], ["## Convergence (dt/2 and one finer level against the shipped setting)", "",
                  "| scene | quantity | shipped | dt/2 | shift | one finer level | shift |", "|---|---|---|---|---|---|---|"]
c0, ch, cf = coal.get(BASE_C, {}), coal.get("coal-dt0.005", {}), coal.get("coal-d28.0", {})
if all("dimensionless" in r for r in (c0, ch, cf)):
    s_dt = ch["dimensionless"] / c0["dimensionless"] - 1
    s_dx = cf["dimensionless"] / c0["dimensionless"] - 1
    conv.append(f"| coalescence | interval / t_cap | {c0['dimensionless']:.4f} | {ch['dimensionless']:.4f} | {100 * s_dt:+.2f} % | "
                f"{cf['dimensionless']:.4f} (D 28.0) | {100 * s_dx:+.2f} % |")
    rows.append(dict(quantity="coalescence interval / t_cap: shift at dt/2", measured=f"{100 * s_dt:+.2f} %", target="reported", verdict="reported"))
    rows.append(dict(quantity="coalescence interval / t_cap: shift at D 28.0 (from 19.8)", measured=f"{100 * s_dx:+.2f} %", target="reported", verdict="reported"))
i0, ih, i_f = imp.get(BASE_I, {}), imp.get("imp-fixed0.025", {}), imp.get(REF_I, {})
if all("t_max" in r for r in (i0, ih, i_f)):
    for q, unit in (("spread_max", "mm"), ("t_max", "ms")):
        s_dt = ih[q] / i0[q] - 1
        s_dx = i_f[q] / i0[q] - 1
        label = "max spread" if q == "spread_max" else "time of max spread"
        conv.append(f"| impact | {label} ({unit}) | {i0[q]:.2f} | {ih[q]:.2f} | {100 * s_dt:+.2f} % | {i_f[q]:.2f} (D 112) | {100 * s_dx:+.2f} % |")
        rows.append(dict(quantity=f"impact {label}: shift at dt/2 (fixed 0.025)", measured=f"{100 * s_dt:+.2f} %", target="reported", verdict="reported"))
        rows.append(dict(quantity=f"impact {label}: shift at D 112 (from 79.2)", measured=f"{100 * s_dx:+.2f} %", target="reported", verdict="reported"))
if all("spread_end" in r for r in (i0, ih, i_f)):
    s_dt = ih["spread_end"] / i0["spread_end"] - 1
    s_dx = i_f["spread_end"] / i0["spread_end"] - 1
    conv.append(f"| impact | spread at 15 ms (mm) | {i0['spread_end']:.2f} | {ih['spread_end']:.2f} | {100 * s_dt:+.2f} % | {i_f['spread_end']:.2f} (D 112) | {100 * s_dx:+.2f} % |")
    rows.append(dict(quantity="impact spread at 15 ms: shift at dt/2 (fixed 0.025)", measured=f"{100 * s_dt:+.2f} %", target="reported", verdict="reported"))
    rows.append(dict(quantity="impact spread at 15 ms: shift at D 112 (from 79.2)", measured=f"{100 * s_dx:+.2f} %", target="reported", verdict="reported"))
    if "t_max" not in ih and all("t_max" in r for r in (i0, i_f)):
        for q, unit, label in (("spread_max", "mm", "max spread"), ("t_max", "ms", "time of max spread")):
            s_dx = i_f[q] / i0[q] - 1
            conv.append(f"| impact | {label} ({unit}) | {i0[q]:.2f} | no recoil of 5 % before 15 ms | - | {i_f[q]:.2f} (D 112) | {100 * s_dx:+.2f} % |")
            rows.append(dict(quantity=f"impact {label}: shift at D 112 (from 79.2)", measured=f"{100 * s_dx:+.2f} %", target="reported", verdict="reported"))
        rows.append(dict(quantity="impact at dt/2 (fixed 0.025): first maximum spread", measured="none: the film keeps spreading slowly to 15 ms",
                         target="reported", verdict="reported"))
conv += ["", "The shipped impact runs at its dt cap 0.05 nearly throughout, so dt/2 is the fixed step 0.025; the coalescence "
         "scene's dt is fixed 0.01, so dt/2 is 0.005.", ""]
lines += conv
carried = carried_blocks(page)  # the converge case's section, kept
open(page, "w").write("\n".join(lines) + "\n" + carried)
print(f"written {page}")
write_results(root, "accuracy", "Accuracy against cost and convergence", rows,
              "\n".join(conv[2:]) + "\n\nThe full study is `docs/accuracy-cost.md`.", ["accuracy-cost.png"])
