#!/usr/bin/env python3
"""Speed and viscosity sweeps of the D 79.2 impact (paper Figs. 15 and 16; claims from
docs/model.md and the paper): the main drop's spread against time after first contact,
its first maximum spread and its time, and whether it lifts off, all from
`dropmpi analyse` (docs/analysis.md).

usage: scripts/validate/sweeps.py ROOT      (ROOT: out/validate; scripts/validate.sh sweeps)

Needs numpy, h5py, matplotlib (scripts/prelude.sh makes .venv) and a dropmpi binary with
`analyse`.
"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from common import analysis_of, ending, figure_path, verdict, write_results  # noqa: E402
from droptools.analysis import impact_summary, mm_per_unit, ms_per_unit  # noqa: E402
from droptools import figures  # noqa: E402,F401  (matplotlib, Agg)
import matplotlib.pyplot as plt  # noqa: E402

root = sys.argv[1]
speed_runs = [(0.3, f"{root}/sweeps/speed0.3"), (0.65, f"{root}/sweeps/speed0.65"), (0.8, f"{root}/impact/d79.2")]
nu_runs = [(1, f"{root}/impact/d79.2"), (3, f"{root}/sweeps/nu3"), (10, f"{root}/sweeps/nu10")]
SAME, SMALLER = 0.05, 0.10  # "nearly unchanged" and "clearly smaller", as we read the paper


def summary(out):
    a, err = analysis_of(out)
    r = dict(a=a, error=err, ended=ending(out, a))
    if a is not None:
        m = a["main_drop"]
        r["spread"] = None if m["max_spread_time"] is None else (m["max_spread_ms"], m["max_spread_mm"])
        r["lifted"] = m["lift_off_time"] is not None
        r["said"] = impact_summary(a)
    return r


fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
rows, said = [], []
lines = ["| run | how it ended | first max spread (mm) | at (ms after first contact) | the main drop lifts off at (ms) |",
         "|---|---|---|---|---|"]
res = {}
for label, runs, ax in (("speed", speed_runs, a1), ("nu", nu_runs, a2)):
    for value, out in runs:
        if not os.path.exists(f"{out}.log"):
            continue
        r = summary(out)
        res[(label, value)] = r
        name = f"{value} m/s" if label == "speed" else f"{value}x water"
        if r["a"] is None:
            lines.append(f"| {label} {name} | {r['ended']} | analysis refused: {r['error'][-100:]} | - | - |")
            continue
        a = r["a"]
        t0, ms, mm = a["run"]["first_contact_time"] or 0.0, ms_per_unit(a), mm_per_unit(a)
        snaps = [s for s in a["snapshots"] if s.get("main")]
        ax.plot([(s["time"] - t0) * ms for s in snaps], [s["main"]["spread"] * mm for s in snaps], label=name)
        s, lift = r["spread"], a["main_drop"]["lift_off_ms"]
        lines.append(f"| {label} {name} | {r['ended']} | {'-' if not s else f'{s[1]:.2f}'} | {'-' if not s else f'{s[0]:.2f}'} | "
                     f"{'no lift-off within the run' if lift is None else f'{lift:.2f}'} |")
        said.append(f"- {label} {name}: {r['said']}.")
    ax.set_xlabel("time after first contact (ms)")
    ax.legend(fontsize=8)
a1.set_ylabel("main drop's spread (mm)")
a1.set_title("speed sweep (paper Fig. 15)")
a2.set_title("viscosity sweep (paper Fig. 16)")
fig.tight_layout()
fig.savefig(figure_path("sweeps.png"), dpi=110)


def ok(r):
    return r is not None and r["a"] is not None and r["spread"] is not None


sp = [res.get(("speed", v)) for v in (0.3, 0.65, 0.8)]
found = []
if all(ok(r) for r in sp):
    sizes = [r["spread"][1] for r in sp]
    times = [r["spread"][0] for r in sp]
    rows.append(dict(quantity="larger speed, larger max spread (0.3 < 0.65 < 0.8 m/s)", measured=", ".join(f"{x:.2f} mm" for x in sizes),
                     target="increasing", verdict=verdict(sizes[0] < sizes[1] < sizes[2])))
    rows.append(dict(quantity="larger speed, earlier max spread", measured=", ".join(f"{x:.2f} ms" for x in times),
                     target="decreasing", verdict=verdict(times[0] > times[1] > times[2])))
    rows.append(dict(quantity="the main drop lifts off at 0.65 and 0.8 m/s, not at 0.3", measured=", ".join("yes" if r["lifted"] else "no" for r in sp),
                     target="no, yes, yes", verdict=verdict(not sp[0]["lifted"] and sp[1]["lifted"] and sp[2]["lifted"])))
    found.append("speed 0.3, 0.65, 0.8 m/s: first maximum spread " + ", ".join(f"{x:.2f}" for x in sizes) + " mm at " +
                 ", ".join(f"{x:.2f}" for x in times) + " ms; the main drop lifts off: " +
                 ", ".join("yes" if r["lifted"] else "no" for r in sp))
nv = [res.get(("nu", v)) for v in (1, 3, 10)]
if all(ok(r) for r in nv):
    s1, s3, s10 = (r["spread"][1] for r in nv)
    rows.append(dict(quantity="first max spread nearly unchanged up to 3x water", measured=f"1x {s1:.2f}, 3x {s3:.2f} mm ({100 * (s3 / s1 - 1):+.1f} %)",
                     target=f"within {100 * SAME:.0f} %", verdict=verdict(abs(s3 / s1 - 1) <= SAME)))
    rows.append(dict(quantity="clearly smaller at 10x water", measured=f"10x {s10:.2f} mm ({100 * (s10 / s1 - 1):+.1f} %)",
                     target=f"at least {100 * SMALLER:.0f} % smaller", verdict=verdict(s10 <= (1 - SMALLER) * s1)))
    found.append(f"viscosity 1x, 3x, 10x water: first maximum spread {s1:.2f}, {s3:.2f}, {s10:.2f} mm")
write_results(root, "sweeps", "Speed and viscosity sweeps (paper Figs. 15, 16)", rows,
              "`input/impact.toml` at D 79.2 with `units.speed` 0.3, 0.65, 0.8 m/s and `units.kinematic_viscosity` 1, 3, 10 cSt "
              f"(water is 1 cSt). 'Nearly unchanged' and 'clearly smaller' are read as within {100 * SAME:.0f} % and at least "
              f"{100 * SMALLER:.0f} % smaller. Events of the main drop from `dropmpi analyse` (docs/analysis.md).\n\n" + "\n".join(lines) +
              "\n\nWhat each run did:\n\n" + "\n".join(said), ["sweeps.png"], summary="; ".join(found))
