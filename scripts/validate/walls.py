#!/usr/bin/env python3
"""Wall strength at each resolution (docs/model.md, the wall): does the paper's sequence
(contact, maximum spread, lift-off, a second contact and a smaller second spread) appear
within the run, and at which drop size and wall core strength c_r? Also what the paper's
literal scene (input/impact-paper.toml) does. Events and the densest particle from
`dropmpi analyse` (docs/analysis.md).

usage: scripts/validate/walls.py ROOT      (ROOT: out/validate; scripts/validate.sh walls)

Needs numpy, h5py, matplotlib (scripts/prelude.sh makes .venv) and a dropmpi binary with
`analyse`.
"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from common import analysis_of, ending, run_cost, scene, verdict, write_results  # noqa: E402
from droptools.analysis import densest, impact_summary  # noqa: E402

root = sys.argv[1]
LEVELS = (19.8, 39.6, 79.2)
STRENGTHS = (10, 30, 100)
# Fewer snapshots than this give no events worth the name (the first and the last only).
MIN_SNAPSHOTS = 10


def path(d, c):
    if (d, c) == (79.2, 30) and not os.path.exists(f"{root}/walls/d79.2-c30.log"):
        return f"{root}/impact/d79.2"  # the impact case's run is this one
    return f"{root}/walls/d{d}-c{c}"


def ms(v):
    return "-" if v is None else f"{v:.2f}"


def pair(t, x):
    return "-" if t is None or x is None else f"{t:.2f}, {x:.2f}"


lines = ["| drop diameter | D / h | wall c_r | how it ended | snapshots | max density (pole) | max spread (ms, mm) | lift-off (ms) | "
         "apex of the bottom (ms) | second contact (ms) | second spread (mm) | paper's sequence |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
rows, found, said, sparse = [], [], [], []
for d in LEVELS:
    for c in STRENGTHS:
        out = path(d, c)
        if not os.path.exists(f"{out}.log"):
            continue
        h = scene(out).get("material", {}).get("h")
        dh = "-" if h is None else f"{d / h:.1f}"
        if not os.path.exists(f"{out}/scene.toml"):
            lines.append(f"| {d} | {dh} | {c} | {ending(out)} | - | - | - | - | - | - | - | no |")
            continue
        a, err = analysis_of(out)
        ended = ending(out, a)
        if a is None:
            lines.append(f"| {d} | {dh} | {c} | {ended} | analysis refused: {err[-100:]} | - | - | - | - | - | - | no |")
            continue
        m, ch, n = a["main_drop"], a["checks"], a["run"]["snapshots"]
        if n < MIN_SNAPSHOTS:
            sparse.append(f"D {d} c_r {c} ({n})")
        second, spread = m["second_max_spread_mm"], m["max_spread_mm"]
        whole = (ended.startswith("ran to") and spread is not None and m["lift_off_time"] is not None
                 and m["second_contact_time"] is not None and second is not None and second < spread)
        if whole:
            found.append((d, c))
        lines.append(f"| {d} | {dh} | {c} | {ended} | {n} | {densest(a):.4f} ({ch['pole']:g}) | "
                     f"{pair(m['max_spread_ms'], spread)} | "
                     f"{ms(m['lift_off_ms'])} | {ms(m['apex_ms'])} | {ms(m['second_contact_ms'])} | {ms(second)} | "
                     f"{'yes' if whole else 'unknown (too few snapshots)' if n < MIN_SNAPSHOTS else 'no'} |")
        said.append(f"- D {d}, c_r {c}: " + (f"only {n} snapshots: its events are not resolved." if n < MIN_SNAPSHOTS
                                             else f"{impact_summary(a)}."))
tried = [(d, c) for d in LEVELS for c in STRENGTHS if os.path.exists(f"{path(d, c)}.log")]
rows.append(dict(quantity="resolution and wall at which the paper's whole sequence appears within the run",
                 measured=", ".join(f"D {d} c_r {c}" for d, c in found) if found else f"none of the {len(tried)} tried",
                 target="at least one (docs/model.md, the wall)",
                 verdict=verdict(bool(found)) + (f" ({len(sparse)} run(s) with too few snapshots for events)" if sparse and not found else "")))
paper = []
for name, what in (("paper", "as shipped"), ("paper-warn", "with wall.barrier_check = \"warn\"")):
    out = f"{root}/walls/{name}"
    if os.path.exists(f"{out}.log"):
        cost = run_cost(out)
        paper.append(f"- `input/impact-paper.toml` {what}: " + (ending(out) if cost["log_error"] else "ran to its end"))
ref = next((path(d, c) for d, c in tried if os.path.exists(f"{path(d, c)}/scene.toml")), None)
w = scene(ref).get("wall", {}) if ref else {}
end = scene(ref).get("units", {}).get("end", "its end") if ref else "its end"
text = (f"`input/impact.toml` ({scene(ref).get('units', {}).get('speed', '?') if ref else '?'}) to {end} at three drop sizes "
        f"and three wall core strengths c_r (range {w.get('range', '?')}, {w.get('rows', '?')} rows at spacing "
        f"{w.get('spacing', '?')}). \"paper's sequence\": a run to its end in which the main drop (docs/analysis.md) spreads "
        "to a maximum, lifts off, touches again and spreads less than the first time (events by `dropmpi analyse`, as in "
        "the impact case).\n\n" + "\n".join(lines) +
        (f"\n\nToo few snapshots for events (their count): {', '.join(sparse)}: these runs need snapshots through the "
         "impact (scripts/validate.sh)." if sparse else "") +
        "\n\nWhat each run did:\n\n" + "\n".join(said) +
        ("\n\nThe paper's own reduced scene:\n\n" + "\n".join(paper) if paper else ""))
write_results(root, "walls", "Wall strength at each resolution", rows, text,
              summary=("the paper's whole sequence appears at " + ", ".join(f"D {d} c_r {c}" for d, c in found)) if found
              else f"none of the {len(tried)} wall and size combinations tried shows the paper's whole sequence")
