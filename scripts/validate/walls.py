"""Wall strength at each resolution (physics.md §12 item 4): does the paper's
sequence (contact, maximum spread, recoil, lift-off, a smaller second spread)
appear within 56 ms, and at which drop size and wall core strength c_r? Also
what the paper's literal scene (input/impact-paper.toml) does."""
import os
import re
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from common import load_csv, run_cost, verdict, write_results  # noqa: E402
from impact_events import events  # noqa: E402

root = sys.argv[1]
LEVELS = (19.8, 39.6, 79.2)
STRENGTHS = (10, 30, 100)


def path(d, c):
    if (d, c) == (79.2, 30) and not os.path.exists(f"{root}/walls/d79.2-c30.log"):
        return f"{root}/impact/d79.2"  # the impact case's run is this one
    return f"{root}/walls/d{d}-c{c}"


def short(line):
    line = line.replace("error: ", "")
    line = re.sub(r"^.*?unstable at ", "", line)
    return line[:100]


lines = ["| drop diameter | D / h | wall c_r | how it ended | max density | max spread (ms, mm) | lift-off (ms) | rebound apex (ms) | second contact (ms) | second spread (mm) | paper's sequence |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]
rows, found = [], []
for d in LEVELS:
    for c in STRENGTHS:
        out = path(d, c)
        if not os.path.exists(f"{out}.log"):
            continue
        cost = run_cost(out)
        ended = "ran to 56 ms" if not cost["log_error"] else "stopped: " + short(cost["log_error"])
        if not os.path.exists(f"{out}/diagnostics.csv"):
            lines.append(f"| {d} | {d / 2.5:.1f} | {c} | {ended} | - | - | - | - | - | - | no |")
            continue
        diag = load_csv(out)
        ev, _ = events(out)
        spread = ev.get("maximum spread")
        second = next((v for k, v in ev.items() if k.startswith("second maximum spread")), None)
        ms = lambda k: "-" if ev.get(k) is None else f"{ev[k][0]:.2f}"
        whole = (not cost["log_error"] and spread is not None and ev.get("lift-off") is not None
                 and ev.get("second contact") is not None and second is not None and second[1] < spread[1])
        if whole:
            found.append((d, c))
        lines.append(f"| {d} | {d / 2.5:.1f} | {c} | {ended} | {diag['max_density'].max():.4f} | "
                     f"{'-' if spread is None else f'{spread[0]:.2f}, {spread[1]:.2f}'} | {ms('lift-off')} | "
                     f"{ms('rebound apex (centre of mass)')} | {ms('second contact')} | {'-' if second is None else f'{second[1]:.2f}'} | "
                     f"{'yes' if whole else 'no'} |")
tried = [(d, c) for d in LEVELS for c in STRENGTHS if os.path.exists(f"{path(d, c)}.log")]
rows.append(dict(quantity="resolution and wall at which the paper's whole sequence appears within 56 ms",
                 measured=", ".join(f"D {d} c_r {c}" for d, c in found) if found else f"none of the {len(tried)} tried",
                 target="at least one (physics.md §12 item 4)", verdict=verdict(bool(found))))
paper = []
for name, what in (("paper", "as shipped"), ("paper-warn", "with wall.barrier_check = \"warn\"")):
    out = f"{root}/walls/{name}"
    if os.path.exists(f"{out}.log"):
        cost = run_cost(out)
        paper.append(f"- `input/impact-paper.toml` {what}: " + (short(cost["log_error"]) if cost["log_error"] else "ran to its end"))
text = ("`input/impact.toml` (0.8 m/s) to 56 ms at three drop sizes and three wall core strengths c_r (range 1.0, "
        "two rows at spacing 0.4). \"paper's sequence\": a run to 56 ms with contact, maximum spread, recoil, lift-off, "
        "a second contact and a second spread smaller than the first (events as in the impact case).\n\n" + "\n".join(lines) +
        "\n\nThe paper's own reduced scene:\n\n" + "\n".join(paper))
write_results(root, "walls", "Wall strength at each resolution", rows, text)
