"""Impact at 0.8 m/s (paper §4, physics.md §11-12) at three resolutions:
events (scripts/impact_events.py), spread and apex against time (paper Fig. 13)
and snapshots coloured by speed (paper Fig. 10)."""
import os
import re
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from impact_events import events, figure  # noqa: E402
from common import figure_path, load_csv, verdict, write_results  # noqa: E402

root = sys.argv[1]
levels = [("d19.8", 19.8), ("d39.6", 39.6), ("d79.2", 79.2)]
rows = []
lines = ["| drop diameter (spacing 0.8) | fluid particles | D / h | how it ended | max spread (ms, mm) | recoil (ms, mm) | spreads again on the wall (ms, mm) | lift-off (ms) | rebound apex (ms) | second contact (ms) | second spread (mm) |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]
fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
for name, dia in levels:
    out = f"{root}/impact/{name}"
    log = f"{out}.log"
    if not os.path.exists(f"{out}/diagnostics.csv"):
        continue
    text = open(log).read()
    fluid = re.search(r"\((\d+) fluid\)", text)
    err = [l for l in text.splitlines() if l.startswith("error:")]
    ending = "ran to 56 ms" if not err else "stopped: " + re.sub(r".*unstable at ", "", err[0])[:90]
    d = load_csv(out)
    a1.plot(d["time_ms"], d["spread_diameter_mm"], label=f"D {dia}")
    a2.plot(d["time_ms"], d["apex_height_mm"], label=f"D {dia}")
    ev, end = events(out)
    get = lambda k: ev.get(k)
    ms = lambda v: "-" if v is None else f"{v[0]:.2f}"
    spread = get("maximum spread")
    second = next((v for k, v in ev.items() if k.startswith("second maximum spread")), None)
    pair = lambda v: "-" if v is None else f"{v[0]:.2f}, {v[1]:.2f}"
    lines.append(f"| {dia} | {fluid.group(1) if fluid else '?'} | {dia / 2.5:.1f} | {ending} | "
                 f"{pair(spread)} | {pair(get('recoil (smallest spread before lift-off)'))} | "
                 f"{pair(get('spreads again without lifting off, largest'))} | "
                 f"{ms(get('lift-off'))} | {ms(get('rebound apex (centre of mass)'))} | {ms(get('second contact'))} | "
                 f"{'-' if second is None else f'{second[1]:.2f}'} |")
    if err:
        rows.append(dict(quantity=f"impact sequence, D {dia}", measured=ending, target="a run to 56 ms", verdict="**miss** (the run stopped)"))
        continue
    if spread is not None:
        e = spread[0] / 8.4 - 1
        rows.append(dict(quantity=f"time of maximum spread, D {dia}", measured=f"{spread[0]:.2f} ms", target="8.4 ms +-15 %", verdict=verdict(abs(e) <= 0.15) + f" ({100 * e:+.0f} %)"))
    apex = get("rebound apex (centre of mass)")
    rows.append(dict(quantity=f"rebound apex, D {dia}", measured="-" if apex is None else f"{apex[0]:.2f} ms",
                     target="29.4 ms +-15 %", verdict="**miss** (no rebound apex within the run)" if apex is None else verdict(abs(apex[0] / 29.4 - 1) <= 0.15) + f" ({100 * (apex[0] / 29.4 - 1):+.0f} %)"))
    lifted = get("lift-off") is not None
    rows.append(dict(quantity=f"lift-off then a smaller second spread, D {dia}", measured=("lift-off" if lifted else "no lift-off") + (", second spread smaller" if (second and spread and second[1] < spread[1]) else ""),
                     target="both", verdict=verdict(lifted and second is not None and spread is not None and second[1] < spread[1])))
    if name == "d79.2":
        figure(out, figure_path("impact-d79.2-snapshots.png"))
a1.set_ylabel("spread diameter (mm)")
a2.set_ylabel("apex height (mm)")
a2.set_xlabel("time (ms)")
for a in (a1, a2):
    a.axvline(8.4, color="k", lw=0.4, ls=":")
    a.axvline(29.4, color="k", lw=0.4, ls="--")
    a.legend(fontsize=8)
a1.set_title("Impact at 0.8 m/s (dotted: paper's max spread 8.4 ms; dashed: apex 29.4 ms)")
fig.tight_layout()
fig.savefig(figure_path("impact-spread-apex.png"), dpi=110)
text = ("`input/impact.toml` (water, 2.8 mm, 0.8 m/s, units by We/Re/Bo with the measured gamma 2.30, wall strength 30) at three "
        "drop diameters in lattice units, h = 2.5. Events from `diagnostics.csv` by `scripts/impact_events.py`: contact when the "
        "lowest attached particle is within the wall's core range; the maximum spread is the first maximum the film recoils "
        "from by 5 %; lift-off when the lowest attached particle stays above the core range for 5 ms.\n\n" + "\n".join(lines) +
        "\n\nThe static contact angle (paper: 100.5 deg) is measured on a drop set down at rest (section \"Static contact "
        "angle\"): these drops do not settle within 56 ms.")
write_results(root, "impact", "Impact at 0.8 m/s (paper §4, Figs. 10 and 13)", rows, text, ["impact-spread-apex.png", "impact-d79.2-snapshots.png"])
