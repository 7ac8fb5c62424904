"""Speed and viscosity sweeps of the D 79.2 impact (paper Figs. 15 and 16;
claims from physics.md §11): spread diameter against time, the first maximum
spread and its time, and whether the drop lifts off."""
import os
import re
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from impact_events import events  # noqa: E402
from common import figure_path, load_csv, verdict, write_results  # noqa: E402

root = sys.argv[1]
speed_runs = [(0.3, f"{root}/sweeps/speed0.3"), (0.65, f"{root}/sweeps/speed0.65"), (0.8, f"{root}/impact/d79.2")]
nu_runs = [(1, f"{root}/impact/d79.2"), (3, f"{root}/sweeps/nu3"), (10, f"{root}/sweeps/nu10")]


def summary(out):
    log = open(f"{out}.log").read()
    err = [l for l in log.splitlines() if l.startswith("error:")]
    ev, _ = events(out)
    spread = ev.get("maximum spread")
    return dict(stopped=re.sub(r".*unstable at ", "", err[0])[:80] if err else None,
                spread=spread, lifted=ev.get("lift-off") is not None, d=load_csv(out))


fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
rows, lines = [], ["| run | how it ended | first max spread (mm) | at (ms) | lift-off |", "|---|---|---|---|---|"]
res = {}
for label, runs, ax in (("speed", speed_runs, a1), ("nu", nu_runs, a2)):
    for value, out in runs:
        if not os.path.exists(f"{out}/diagnostics.csv"):
            continue
        r = summary(out)
        res[(label, value)] = r
        name = f"{value} m/s" if label == "speed" else f"{value}x water"
        ax.plot(r["d"]["time_ms"], r["d"]["spread_diameter_mm"], label=name)
        s = r["spread"]
        lines.append(f"| {label} {name} | {r['stopped'] or 'ran to 56 ms'} | {'-' if not s else f'{s[1]:.2f}'} | {'-' if not s else f'{s[0]:.2f}'} | {'yes' if r['lifted'] else 'no'} |")
    ax.set_xlabel("time (ms)")
    ax.legend(fontsize=8)
a1.set_ylabel("spread diameter (mm)")
a1.set_title("speed sweep (paper Fig. 15)")
a2.set_title("viscosity sweep (paper Fig. 16)")
fig.tight_layout()
fig.savefig(figure_path("sweeps.png"), dpi=110)

sp = [res.get(("speed", v)) for v in (0.3, 0.65, 0.8)]
if all(sp) and all(r["spread"] for r in sp):
    sizes = [r["spread"][1] for r in sp]
    times = [r["spread"][0] for r in sp]
    rows.append(dict(quantity="larger speed, larger max spread (0.3 < 0.65 < 0.8 m/s)", measured=", ".join(f"{x:.2f} mm" for x in sizes), target="increasing", verdict=verdict(sizes[0] < sizes[1] < sizes[2])))
    rows.append(dict(quantity="larger speed, earlier max spread", measured=", ".join(f"{x:.2f} ms" for x in times), target="decreasing", verdict=verdict(times[0] > times[1] > times[2])))
    rows.append(dict(quantity="lift-off at 0.65 and 0.8 m/s, not at 0.3", measured=", ".join("yes" if r["lifted"] else "no" for r in sp), target="no, yes, yes", verdict=verdict(not sp[0]["lifted"] and sp[1]["lifted"] and sp[2]["lifted"])))
nv = [res.get(("nu", v)) for v in (1, 3, 10)]
if all(nv) and all(r["spread"] for r in nv):
    s1, s3, s10 = (r["spread"][1] for r in nv)
    rows.append(dict(quantity="first max spread nearly unchanged up to 3x water", measured=f"1x {s1:.2f}, 3x {s3:.2f} mm ({100 * (s3 / s1 - 1):+.1f} %)", target="within 5 %", verdict=verdict(abs(s3 / s1 - 1) <= 0.05)))
    rows.append(dict(quantity="clearly smaller at 10x water", measured=f"10x {s10:.2f} mm ({100 * (s10 / s1 - 1):+.1f} %)", target="at least 10 % smaller", verdict=verdict(s10 <= 0.9 * s1)))
write_results(root, "sweeps", "Speed and viscosity sweeps (paper Figs. 15, 16)", rows,
              "`input/impact.toml` at D 79.2 with `units.speed` 0.3, 0.65, 0.8 m/s and `units.kinematic_viscosity` 1, 3, 10 cSt "
              "(water is 1 cSt). 'Nearly unchanged' and 'clearly smaller' are read as within 5 % and at least 10 % smaller.\n\n" + "\n".join(lines),
              ["sweeps.png"])
