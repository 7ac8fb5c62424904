#!/usr/bin/env python3
"""The shipped impact converged (issue 15): input/impact.toml at D 79.2 (the impact
case's run), 112 and 158.4, and D 79.2 at half the time step. The main drop's events
from `dropmpi analyse` (docs/analysis.md) at each level, a convergence table with the
observed order and a Richardson extrapolation in the resolution 1/D (the levels are
sqrt(2) apart), the targets judged on the converged numbers, and the film-resolution
rule checked: does the thinnest film grow in proportion to the drop?

Writes out/validate/converge/results.json (docs/validation.md) and the section
"The impact converged" of docs/accuracy-cost.md.

usage: scripts/validate/converge.py ROOT      (ROOT: out/validate; scripts/validate.sh converge)
"""
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from common import REPO, figure_path, finished_run, replace_block, verdict, write_results  # noqa: E402
from droptools.analysis import impact_summary  # noqa: E402
from droptools import figures  # noqa: E402

PAPER_SPREAD_MS, PAPER_APEX_MS, TOL = figures.PAPER_MAX_SPREAD_MS, figures.PAPER_APEX_MS, 0.15
FRAGMENTS = 0.05
root = sys.argv[1]
levels = [(79.2, f"{root}/impact/d79.2"), (112.0, f"{root}/converge/d112.0"), (158.4, f"{root}/converge/d158.4")]
half_dt = f"{root}/converge/d79.2-dt2"
# (key, label, unit) of the main drop's events (dropmpi analyse, main_drop).
QUANTITIES = [("max_spread_ms", "time of maximum spread", "ms"), ("max_spread_mm", "maximum spread", "mm"),
              ("lift_off_ms", "lift-off", "ms"), ("apex_ms", "apex of the bottom", "ms"),
              ("apex_mm", "apex height of the bottom", "mm"), ("second_contact_ms", "second contact", "ms"),
              ("second_max_spread_mm", "second spread", "mm"), ("fragments", "most fluid outside the main drop", "%"),
              ("film", "thinnest film", "H")]


def fmt(v, unit=""):
    if v is None:
        return "-"
    return f"{100 * v:.1f}" if unit == "%" else f"{v:.2f}"


def values(a):
    m = a["main_drop"]
    v = {k: m.get(k) for k, _, _ in QUANTITIES if k in m}
    v["fragments"] = a["fragments"]["max_mass_fraction"]
    v["film"] = m.get("thinnest_film_over_H")
    return v


def richardson(f, ratio=math.sqrt(2.0)):
    """(order p, extrapolated value, note) from three levels f[0..2] (coarse to fine,
    `ratio` apart in resolution); the extrapolation only when the sequence is monotone
    with 0.5 <= p <= 4, else None and why."""
    if f[2] is None and f[0] is not None and f[1] is not None:
        return None, None, "two levels only"
    if any(x is None for x in f):
        return None, None, "the event is missing at some level"
    d1, d2 = f[1] - f[0], f[2] - f[1]
    if d2 == 0.0:
        return None, f[2], "the two finest levels agree"
    if d1 * d2 <= 0.0:
        return None, None, "not monotone in resolution"
    p = math.log(abs(d1 / d2)) / math.log(ratio)
    if not 0.5 <= p <= 4.0:
        return p, None, f"observed order {p:.2f} outside 0.5-4"
    return p, f[2] + d2 / (ratio ** p - 1.0), ""


runs, have = [], {}
detail = ["| run | fluid particles | how it ended | wall-clock on 2 cores (min) | max spread (ms, mm) | lift-off (ms) | "
          "apex of the bottom (ms, mm) | second contact (ms) | second spread (mm) | most fluid outside the main drop | "
          "thinnest film (H, at ms) |", "|---|---|---|---|---|---|---|---|---|---|---|"]
said = []
for label, out in [(f"D {d}", o) for d, o in levels] + [("D 79.2, dt/2", half_dt)]:
    if not os.path.exists(f"{out}.log"):
        continue
    a, cost, minutes, end, blank = finished_run(out, particles=(out == levels[-1][1]))
    if blank is not None:
        detail.append(f"| {label} | {cost['fluid'] or '-'} | {end} | {minutes} | {blank} |" + " - |" * 6)
        continue
    m, v = a["main_drop"], values(a)
    have[label] = dict(a=a, v=v, end=end, out=out, seconds=cost["seconds"])
    runs.append((label, a))
    said.append(f"- {label}: {impact_summary(a)}.")
    detail.append(f"| {label} | {cost['fluid'] or '-'} | {end} | {minutes} | {fmt(m['max_spread_ms'])}, {fmt(m['max_spread_mm'])} | "
                  f"{fmt(m['lift_off_ms'])} | {fmt(m['apex_ms'])}, {fmt(m['apex_mm'])} | {fmt(m['second_contact_ms'])} | "
                  f"{fmt(m['second_max_spread_mm'])} | {fmt(v['fragments'], '%')} % | {fmt(v['film'])}, at {fmt(m['thinnest_film_ms'])} |")

names = [f"D {d}" for d, _ in levels]
table = ["| quantity | D 79.2 | D 112 | D 158.4 | observed order p | extrapolated (1/D -> 0) | D 79.2 at dt/2 | shift at dt/2 |",
         "|---|---|---|---|---|---|---|---|"]
converged = {}
for key, label, unit in QUANTITIES:
    f = [have[n]["v"].get(key) if n in have else None for n in names]
    p, ext, note = richardson(f)
    # The converged value: the extrapolation where it is trusted, else the finest level.
    finest = next((x for x in reversed(f) if x is not None), None)
    converged[key] = (ext if ext is not None else finest, "extrapolated" if ext is not None else
                      ("the finest level" if finest is not None else "none"), note)
    dt2 = have.get("D 79.2, dt/2", {}).get("v", {}).get(key)
    shift = "-" if dt2 is None or f[0] in (None, 0.0) else f"{100 * (dt2 / f[0] - 1):+.1f} %"
    table.append(f"| {label} ({unit}) | " + " | ".join(fmt(x, unit) for x in f) +
                 f" | {'-' if p is None else f'{p:.2f}'} | {fmt(ext, unit) if ext is not None else '- (' + note + ')'} | "
                 f"{fmt(dt2, unit)} | {shift} |")

rows = []
finest = next((n for n in reversed(names) if n in have), None)
basis = lambda key: f"{converged[key][1]}" + (f"; {converged[key][2]}" if converged[key][2] and converged[key][1] != "extrapolated" else "")
if finest is not None:
    t, _, _ = converged["max_spread_ms"]
    rows.append(dict(quantity="time of maximum spread, converged", measured="-" if t is None else f"{t:.2f} ms ({basis('max_spread_ms')})",
                     target=f"{PAPER_SPREAD_MS} ms +-{100 * TOL:.0f} %",
                     verdict="**miss** (no maximum)" if t is None else verdict(abs(t / PAPER_SPREAD_MS - 1) <= TOL) + f" ({100 * (t / PAPER_SPREAD_MS - 1):+.0f} %)"))
    t, _, _ = converged["apex_ms"]
    lift = have[finest]["v"].get("lift_off_ms")
    why = ("the main drop does not lift off within 56 ms at any level" if lift is None
           else f"the main drop lifts off at {lift:.2f} ms at {finest} and has no apex within the run")
    rows.append(dict(quantity="rebound apex (the main drop's bottom), converged",
                     measured=f"{t:.2f} ms ({basis('apex_ms')})" if t is not None else f"- ({why})",
                     target=f"{PAPER_APEX_MS} ms +-{100 * TOL:.0f} %",
                     verdict=f"**miss** ({why})" if t is None else verdict(abs(t / PAPER_APEX_MS - 1) <= TOL) + f" ({100 * (t / PAPER_APEX_MS - 1):+.0f} %)"))
    fr = have[finest]["v"]["fragments"]
    rows.append(dict(quantity=f"one main drop: fluid outside it at any time, {finest}", measured=f"{100 * fr:.1f} %",
                     target=f"below {100 * FRAGMENTS:.0f} %", verdict=verdict(fr < FRAGMENTS)))
    m = have[finest]["a"]["main_drop"]
    second, first = m.get("second_max_spread_mm"), m.get("max_spread_mm")
    ok = m.get("second_contact_ms") is not None and second is not None and first is not None and second < first
    rows.append(dict(quantity=f"a second contact and a second spread smaller than the first within 56 ms, {finest}",
                     measured=(f"second contact at {m['second_contact_ms']:.2f} ms" if m.get("second_contact_ms") is not None else "no second contact")
                     + (f", second spread {second:.2f} mm against {first:.2f} mm" if second is not None and first is not None else ""),
                     target="both", verdict=verdict(ok)))
    for n in names[1:]:
        if n in have and "D 79.2" in have:
            for key, label in (("max_spread_ms", "time of maximum spread"), ("lift_off_ms", "lift-off")):
                a0, a1 = have["D 79.2"]["v"].get(key), have[n]["v"].get(key)
                if a0 is not None and a1 is not None:
                    rows.append(dict(quantity=f"{label}: shift from D 79.2 to {n}", measured=f"{100 * (a1 / a0 - 1):+.1f} %",
                                     target="reported", verdict="reported"))

# The film-resolution rule: film (in H) over D constant if the film grows with the drop.
film_lines = []
films = [(d, have[f"D {d}"]["v"]["film"]) for d, _ in levels if f"D {d}" in have and have[f"D {d}"]["v"]["film"] is not None]
if films:
    film_lines = ["| D | thinnest film (H) | film / D x 100 (H per drop diameter) | the size the rule names for 2 H |", "|---|---|---|---|"]
    for d, f in films:
        keep = "-" if f <= 0 else (f"{d * 2.0 / f:.0f}" if f < 2.0 else "already above 2 H")
        film_lines.append(f"| {d} | {f:.2f} | {100 * f / d:.2f} | {keep} |")
    if len(films) >= 2 and films[0][1] > 0:
        grow = films[-1][1] / films[0][1]
        rows.append(dict(quantity=f"film-resolution rule: the thinnest film from D {films[0][0]} to {films[-1][0]}",
                         measured=f"x{grow:.2f} for x{films[-1][0] / films[0][0]:.2f} in D", target="grows in proportion to D (the rule's assumption)",
                         verdict="reported"))

figs = []
if runs:
    figures.fig_spread_apex_runs(runs, figure_path("converge-spread-apex.png"),
                                 title=f"Impact on the 100 deg wall at three resolutions and dt/2 (paper: max spread {PAPER_SPREAD_MS} ms, apex {PAPER_APEX_MS} ms)")
    figs.append("converge-spread-apex.png")
if finest is not None:
    figures.fig_sequence(have[finest]["a"], have[finest]["out"], figure_path("converge-snapshots.png"))
    figs.append("converge-snapshots.png")

text = ("`input/impact.toml` as shipped (the 100 deg wall, pair noise, the continued equation of state) at drop diameters "
        "79.2, 112 and 158.4 (sqrt(2) apart; the wall, the box and the relaxation grow with D above 79.2) and D 79.2 at half "
        "the time step (cap 0.025, Courant number 0.125), each to 56 ms. Events of the main drop from `dropmpi analyse`, "
        "times after first contact, to the snapshot interval (0.25 ms; 0.125 ms at dt/2).\n\n" + "\n".join(detail) +
        "\n\nConvergence (observed order p from the three levels; the Richardson extrapolation only where the levels are "
        "monotone and 0.5 <= p <= 4):\n\n" + "\n".join(table) +
        ("\n\nThe film-resolution rule (`wall.film_warning`, docs/model.md §25): the thinnest film of the main drop at each "
         "level.\n\n" + "\n".join(film_lines) if film_lines else "") +
        "\n\nWhat each run did:\n\n" + "\n".join(said))
write_results(root, "converge", "The impact converged (issue 15)", rows, text, figs,
              summary=" ".join(s[2:] for s in said))
page = os.path.join(REPO, "docs", "accuracy-cost.md")
replace_block(page, "converge", "## The impact converged: resolution and dt (scripts/validate.sh converge)\n\n" + text +
              "\n\n" + "\n".join(f"![{f}](figures/validation/{f})" for f in figs))

# The shipped setting (D 79.2) against the converged numbers, for verdicts.py (README).
import json  # noqa: E402
json.dump(dict(finest=finest, finest_minutes=None if finest is None or have[finest]["seconds"] is None else have[finest]["seconds"] / 60,
               quantities={key: dict(label=label, unit=unit, shipped=have.get("D 79.2", {}).get("v", {}).get(key),
                                     converged=converged[key][0], basis=converged[key][1])
                           for key, label, unit in QUANTITIES}),
          open(os.path.join(root, "converge", "converged.json"), "w"), indent=1)
