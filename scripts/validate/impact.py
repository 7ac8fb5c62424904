#!/usr/bin/env python3
"""Impact at 0.8 m/s (paper §4, docs/model.md) at three resolutions: the main drop's
events from `dropmpi analyse` (docs/analysis.md), its spread and height against time
(paper Fig. 13), and the sequence at the paper's Fig. 10 stages, its fragments and its
hexagonal order for the finest drop.

usage: scripts/validate/impact.py ROOT      (ROOT: out/validate; scripts/validate.sh impact)

Needs numpy, h5py, matplotlib (scripts/prelude.sh makes .venv) and a dropmpi binary with
`analyse` (droptools.analysis.find_binary).
"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from common import analysis_of, ending, figure_path, log_facts, scene, verdict, write_results  # noqa: E402
from droptools.analysis import impact_summary  # noqa: E402
from droptools import figures  # noqa: E402

PAPER_SPREAD_MS, PAPER_APEX_MS, TOL = figures.PAPER_MAX_SPREAD_MS, figures.PAPER_APEX_MS, 0.15
FINEST = "d79.2"

root = sys.argv[1]
levels = [("d19.8", 19.8), ("d39.6", 39.6), ("d79.2", 79.2)]


def ms(v):
    return "-" if v is None else f"{v:.2f}"


def pair(t, x):
    return "-" if t is None or x is None else f"{t:.2f}, {x:.2f}"


def film(m):
    f = m["thinnest_film_over_H"]
    return "-" if f is None else f"{f:.2f}, at {ms(m['thinnest_film_ms'])}"


def pct(f):
    return "-" if f is None else f"{100 * f:.0f} %"


rows, runs, summaries, figs = [], [], [], ["impact-spread-apex.png"]
lines = ["| drop diameter (spacing 0.8) | fluid particles | D / h | how it ended | snapshots (interval, ms) | "
         "max spread (ms, mm) | lift-off (ms) | main drop's share at the end | apex of the bottom (ms, mm) | "
         "apex of the centre of mass (ms, mm) | second contact (ms) | second spread (ms, mm) | fragments (most at once) | "
         "most fluid outside the main drop | thinnest film (H, at ms) |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
for name, dia in levels:
    out = f"{root}/impact/{name}"
    if not os.path.exists(f"{out}.log"):
        continue
    a, err = analysis_of(out, particles=(name == FINEST))  # the finest one's figures need the particles
    end = ending(out, a)
    if a is None:
        lines.append(f"| {dia} | - | - | {end} | analysis refused: {err[-120:]} |" + " - |" * 10)
        rows.append(dict(quantity=f"impact sequence, D {dia}", measured="no analysis", target="a run to its end",
                         verdict="**miss** (" + err[-100:] + ")"))
        continue
    run, m, fr = a["run"], a["main_drop"], a["fragments"]
    first = a["snapshots"][0]
    n = first["n_fluid"] + first["n_excluded"]
    interval = run["snapshot_interval"] * run["units"]["time_s"] * 1e3 if run.get("snapshot_interval") and run.get("units") else None
    lines.append(f"| {dia} | {n} | {dia / run['h']:.1f} | {end} | {run['snapshots']} ({ms(interval)}) | "
                 f"{pair(m['max_spread_ms'], m['max_spread_mm'])} | {ms(m['lift_off_ms'])} | {pct(m['mass_fraction_last'])} | "
                 f"{pair(m['apex_ms'], m['apex_mm'])} | {pair(m.get('apex_com_ms'), m['apex_com_mm'])} | {ms(m['second_contact_ms'])} | "
                 f"{pair(m['second_max_spread_ms'], m['second_max_spread_mm'])} | {fr['max_count']} | {pct(fr['max_mass_fraction'])} | "
                 f"{film(m)} |")
    summaries.append((dia, impact_summary(a)))
    if not end.startswith("ran to"):
        rows.append(dict(quantity=f"impact sequence, D {dia}", measured=end, target="a run to its end",
                         verdict="**miss** (the run stopped)" if end.startswith("stopped") else "**miss** (incomplete)"))
        continue
    runs.append((f"D {dia}", a))
    if m["max_spread_ms"] is not None:
        e = m["max_spread_ms"] / PAPER_SPREAD_MS - 1
        rows.append(dict(quantity=f"time of maximum spread, D {dia}", measured=f"{m['max_spread_ms']:.2f} ms",
                         target=f"{PAPER_SPREAD_MS} ms +-{100 * TOL:.0f} %", verdict=verdict(abs(e) <= TOL) + f" ({100 * e:+.0f} %)"))
    else:
        rows.append(dict(quantity=f"time of maximum spread, D {dia}", measured="no maximum spread within the run",
                         target=f"{PAPER_SPREAD_MS} ms +-{100 * TOL:.0f} %", verdict="**miss**"))
    if m["apex_ms"] is not None:
        e = m["apex_ms"] / PAPER_APEX_MS - 1
        rows.append(dict(quantity=f"rebound apex (the main drop's bottom), D {dia}", measured=f"{m['apex_ms']:.2f} ms",
                         target=f"{PAPER_APEX_MS} ms +-{100 * TOL:.0f} %", verdict=verdict(abs(e) <= TOL) + f" ({100 * e:+.0f} %)"))
    else:
        why = ("the main drop does not lift off within the run" if m["lift_off_ms"] is None else
               "the main drop lifts off at " + f"{m['lift_off_ms']:.2f} ms but does not fall back within the run")
        rows.append(dict(quantity=f"rebound apex (the main drop's bottom), D {dia}", measured="-",
                         target=f"{PAPER_APEX_MS} ms +-{100 * TOL:.0f} %", verdict=f"**miss** ({why})"))
    # The paper's drop lifts off whole: the main drop must then hold most of the fluid
    # (a piece of a broken film that leaves the wall is not the drop's rebound).
    share = m.get("lift_off_mass_fraction")
    lifted = m["lift_off_ms"] is not None and share is not None and share >= 0.5
    second, spread = m["second_max_spread_mm"], m["max_spread_mm"]
    if m["lift_off_ms"] is not None:
        measured = f"the main drop ({pct(share)} of the fluid) lifts off at {m['lift_off_ms']:.2f} ms"
        measured += (f"; second spread {second:.2f} mm against {spread:.2f} mm" if second is not None and spread is not None
                     else "; no second spread within the run")
    else:
        measured = "the main drop does not lift off within the run"
    rows.append(dict(quantity=f"lift-off, then a second spread smaller than the first, D {dia}", measured=measured,
                     target="both, the main drop holding at least half the fluid at lift-off", verdict=verdict(lifted and second is not None and spread is not None and second < spread)))
    if name == FINEST:
        for kind, fn in (("snapshots", figures.fig_sequence), ("fragments", figures.fig_fragments), ("psi6", figures.fig_psi6)):
            fn(a, out, figure_path(f"impact-{name}-{kind}.png"))
            figs.append(f"impact-{name}-{kind}.png")
if runs:
    figures.fig_spread_apex_runs(runs, figure_path("impact-spread-apex.png"),
                                 title=f"Impact: the main drop (paper Fig. 13: max spread {PAPER_SPREAD_MS} ms, "
                                       f"rebound apex {PAPER_APEX_MS} ms)")
else:
    figs.remove("impact-spread-apex.png")

ref = next((f"{root}/impact/{n}" for n, _ in reversed(levels) if os.path.exists(f"{root}/impact/{n}/scene.toml")), None)
sc = scene(ref) if ref else {}
u, w = sc.get("units", {}), sc.get("wall", {})
facts = log_facts(ref) if ref else {"gamma": None}
gamma = f"the model's gamma {facts['gamma']}" if facts["gamma"] is not None else "the model's gamma"
angles = [(lab, a["contact_angle_deg"]) for lab, a in runs]
rest = [f"{lab}: {ang:.1f} deg" for lab, ang in angles if ang is not None]
text = (f"`input/impact.toml` ({u.get('liquid', '?')}, {u.get('diameter', '?')}, {u.get('speed', '?')}, units by We/Re/Bo "
        f"with {gamma}, wall strength {w.get('strength', '?')}) at three drop diameters in lattice "
        f"units, h = {sc.get('material', {}).get('h', '?')}. Events of the main drop (the largest cluster of particles "
        "closer than h/2) from `dropmpi analyse` (docs/analysis.md), times after its first contact: the maximum spread "
        "is the first one it recoils from by 5 %; lift-off the first snapshot after it in which the main drop no longer "
        "touches the wall (its lowest particle beyond the wall's interaction range); the apex the highest bottom "
        "between lift-off and the second contact. Their precision is the snapshot interval (column 5).\n\n" +
        "\n".join(lines) + "\n\nWhat each run did:\n\n" + "\n".join(f"- D {dia}: {said}." for dia, said in summaries) +
        "\n\nThe static contact angle (paper: 100.5 deg) is measured on a drop set down at rest (section \"Static "
        "contact angle\"). " + ("At the end of these runs " + ", ".join(rest) + " (the main drop at rest)." if rest else
                                "None of these drops is at rest at the end of its run (`dropmpi analyse` gives no contact angle)."))
write_results(root, "impact", "Impact at 0.8 m/s (paper §4, Figs. 10 and 13)", rows, text, figs,
              summary=" ".join(f"D {dia}: {said}." for dia, said in summaries))
