#!/usr/bin/env python3
"""Beyond the paper (issue 15): the D 79.2 drop of input/impact.toml at 0.8 m/s on the
100 deg (the impact case's run), 150 and 170 deg walls, and on the 170 deg wall at 0.65 and
0.3 m/s too. From `dropmpi analyse` (docs/analysis.md): which outcomes rebound (the main
drop, at least half the fluid, leaves the wall), the contact time (first contact to
lift-off), the maximum spread, and the restitution coefficient e = the main drop's upward
centre-of-mass speed at lift-off over its downward speed at the start (negative: the drop
left the wall still moving down, detached by a pinch-off at its foot rather than bounced). For a bouncing drop
the contact time is nearly independent of the speed (Richard, Clanet & Quere 2002: about
2.6 sqrt(rho R^3 / gamma) in 3D); it is given here over sqrt(rho R^3 / gamma) of the real
drop (water, R 1.4 mm: 6.17 ms).

usage: scripts/validate/rebound.py ROOT      (ROOT: out/validate; scripts/validate.sh rebound)
"""
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from common import analysis_of, ending, figure_path, finished_run, verdict, write_results  # noqa: E402
from droptools.analysis import impact_summary  # noqa: E402
from droptools import figures  # noqa: E402

root = sys.argv[1]
# Water at 20 C and the 2.8 mm drop of input/impact.toml's [units].
RHO, GAMMA, RADIUS = 998.0, 0.0727, 1.4e-3
T_CAP_MS = 1e3 * math.sqrt(RHO * RADIUS ** 3 / GAMMA)
SAME = 0.15  # "nearly independent of the speed": within +-15 % of the mean
PAPER_SPREAD_MS, PAPER_APEX_MS = figures.PAPER_MAX_SPREAD_MS, figures.PAPER_APEX_MS
runs = [(100, 0.8, f"{root}/impact/d79.2"), (150, 0.8, f"{root}/rebound/t150-u0.8"), (170, 0.8, f"{root}/rebound/t170-u0.8"),
        (170, 0.65, f"{root}/rebound/t170-u0.65"), (170, 0.3, f"{root}/rebound/t170-u0.3")]


def restitution(a):
    """e from the main drop's centre-of-mass speed: upward at the lift-off snapshot over
    downward in the first snapshot; None without a lift-off."""
    m, run = a["main_drop"], a["run"]
    if m.get("lift_off_time") is None or not a["snapshots"]:
        return None
    at = (run.get("first_contact_time") or 0.0) + m["lift_off_time"]
    snap = min(a["snapshots"], key=lambda s: abs(s["time"] - at))
    v_in = -a["snapshots"][0]["main"]["com_velocity"][1]
    v_up = snap["main"]["com_velocity"][1] if snap.get("main") else None
    return None if v_up is None or v_in <= 0 else v_up / v_in


def adhesion_over_impact(angle, speed, spread_mm):
    """The work to peel the film off the wall at its maximum spread, gamma (1 + cos theta)
    per unit length of contact (2D: per unit depth), over the drop's kinetic energy at
    impact, rho pi R^2 U^2 / 2: the share of the impact energy the recoil must give back
    just to leave the wall."""
    work = GAMMA * (1.0 + math.cos(math.radians(angle))) * spread_mm * 1e-3
    return work / (0.5 * RHO * math.pi * RADIUS ** 2 * speed ** 2)


def off_the_wall(a):
    """The share of the fluid in pieces that do not touch the wall in the last snapshot
    (their lowest particle beyond the wall's interaction range, docs/analysis.md)."""
    rng = (a["run"].get("wall") or {}).get("interaction_range")
    last = a["snapshots"][-1] if a["snapshots"] else {}
    if rng is None:
        return 0.0
    return sum(c["mass_fraction"] for c in last.get("clusters", []) if c["bottom"] >= rng)


lines = ["| wall | speed (m/s) | how it ended | wall-clock (min) | outcome | max spread (ms, mm) | contact time (ms) | "
         "contact time / sqrt(rho R^3/gamma) | restitution e | adhesion work at max spread / impact energy | "
         "fluid outside the main drop (most) |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]
rows, said, fig_runs, contact, outcome_of = [], [], [], {}, {}
for angle, speed, out in runs:
    if not os.path.exists(f"{out}.log"):
        continue
    a, cost, minutes, end, blank = finished_run(out)
    if blank is not None:
        lines.append(f"| {angle} deg | {speed} | {end} | {minutes} | {blank} |" + " - |" * 6)
        continue
    m, fr = a["main_drop"], a["fragments"]
    share = m.get("lift_off_mass_fraction") or 0.0
    e = restitution(a)
    off = off_the_wall(a)
    if m.get("lift_off_ms") is None:
        outcome = "stays on the wall"
    elif e is not None and e <= 0:
        outcome = "detaches with its centre of mass moving down (a pinch-off at its foot, not a bounce)"
    elif share >= 0.5:
        outcome = f"rebounds ({100 * share:.0f} % of the fluid)"
    else:
        outcome = f"the film breaks; the main piece ({100 * share:.0f} % of the fluid) rebounds"
    outcome += f"; {100 * off:.0f} % of the fluid off the wall at the end"
    outcome_of[(angle, speed)] = (m, e)
    # The contact time of the main piece that bounces (e > 0), whole or not.
    t_c = m.get("lift_off_ms") if e is not None and e > 0 else None
    if t_c is not None:
        contact[(angle, speed)] = t_c
    spread = "-" if m.get("max_spread_ms") is None else f"{m['max_spread_ms']:.2f}, {m['max_spread_mm']:.2f}"
    peel = None if m.get("max_spread_mm") is None else adhesion_over_impact(angle, speed, m["max_spread_mm"])
    lines.append(f"| {angle} deg | {speed} | {end} | {minutes} | {outcome} | {spread} | {'-' if t_c is None else f'{t_c:.2f}'} | "
                 f"{'-' if t_c is None else f'{t_c / T_CAP_MS:.2f}'} | {'-' if e is None else f'{e:.2f}'} | "
                 f"{'-' if peel is None else f'{peel:.3f}'} | "
                 f"{100 * fr['max_mass_fraction']:.1f} % |")
    said.append(f"- {angle} deg, {speed} m/s: {impact_summary(a)}.")
    fig_runs.append((f"{angle} deg, {speed} m/s", a))
    rows.append(dict(quantity=f"outcome on the {angle} deg wall at {speed} m/s", measured=outcome +
                     ("" if t_c is None else f"; contact time {t_c:.2f} ms") + ("" if e is None else f"; e = {e:.2f}"),
                     target="reported", verdict="reported"))

# Which steps of the paper's sequence (0.8 m/s) each wall reproduces.
steps_of = {}
for angle, speed, out in runs:
    if speed != 0.8 or (angle, speed) not in outcome_of:
        continue
    m, e = outcome_of[(angle, speed)]
    share = m.get("lift_off_mass_fraction") or 0.0
    steps = [("maximum spread at 8.4 ms +-15 %", m.get("max_spread_ms") is not None and abs(m["max_spread_ms"] / PAPER_SPREAD_MS - 1) <= 0.15),
             ("the whole drop (95 % or more) bounces", m.get("lift_off_ms") is not None and e is not None and e > 0 and share >= 0.95),
             ("apex at 29.4 ms +-15 %", m.get("apex_ms") is not None and abs(m["apex_ms"] / PAPER_APEX_MS - 1) <= 0.15),
             ("a second contact within the run", m.get("second_contact_ms") is not None)]
    steps_of[angle] = steps
    rows.append(dict(quantity=f"the paper's sequence on the {angle} deg wall (0.8 m/s)",
                     measured="; ".join(f"{name}: {'yes' if ok else 'no'}" for name, ok in steps),
                     target="reported", verdict="reported"))

speeds = [(u, contact[(170, u)]) for u in (0.3, 0.65, 0.8) if (170, u) in contact]
if len(speeds) >= 2:
    ts = [t for _, t in speeds]
    mean = sum(ts) / len(ts)
    worst = max(abs(t / mean - 1) for t in ts)
    rows.append(dict(quantity=f"contact time on the 170 deg wall at {', '.join(str(u) for u, _ in speeds)} m/s",
                     measured=", ".join(f"{t:.2f}" for t in ts) + f" ms (at most {100 * worst:.0f} % from their mean)",
                     target=f"nearly independent of the speed (within +-{100 * SAME:.0f} %)", verdict=verdict(worst <= SAME)))
elif any(a == 170 for a, _, o in runs if os.path.exists(f"{o}.log")):
    rows.append(dict(quantity="contact time on the 170 deg wall at three speeds",
                     measured=f"{len(speeds)} of the runs rebound", target="nearly independent of the speed", verdict="**miss**"))

figs = []
if fig_runs:
    figures.fig_spread_apex_runs(fig_runs, figure_path("rebound-spread-apex.png"),
                                 title="Impact on 100, 150 and 170 deg walls (D 79.2)")
    figs.append("rebound-spread-apex.png")
# The snapshots of every finished run but 100 deg (the impact case's figure): the
# outcomes above are read off them too.
for angle, speed, out in runs:
    if angle != 100 and os.path.exists(f"{out}/scene.toml") and ending(out).startswith("ran to"):
        a, _ = analysis_of(out, particles=True)
        if a is not None:
            name = f"rebound-t{angle}-u{speed}-snapshots.png"
            figures.fig_sequence(a, out, figure_path(name))
            figs.append(name)

text = ("The drop of `input/impact.toml` (D 79.2) with `wall.contact_angle` 100 (the impact case's run), 150 and 170 deg "
        "(the calibrated wall attraction, docs/validation.md, the angles case), to 56 ms. The adhesion work is "
        "gamma (1 + cos theta) times the maximum spread, per unit depth, over the impact energy rho pi R^2 U^2 / 2 of "
        "the real drop (water, 2.8 mm): what the recoil must give back just to leave the wall (the walls have no "
        "contact-angle hysteresis, docs/validation.md, the hysteresis case, so the receding angle is the static one). Outcomes: the main drop "
        "rebounds when it leaves the wall moving up (e > 0) holding at least half the fluid; the film breaks when the "
        "main piece that leaves holds less; a drop that leaves with e <= 0 detaches rather than bounces. The contact time runs from first contact to lift-off, to the snapshot "
        "interval (0.25 ms at 0.8 m/s), for the main piece that bounces (e > 0), whole or not; e is the main drop's "
        f"upward centre-of-mass speed at lift-off over its downward speed at the start; sqrt(rho R^3 / gamma) = {T_CAP_MS:.2f} ms for the 2.8 mm water drop.\n\n" + "\n".join(lines) +
        "\n\nWhat each run did:\n\n" + "\n".join(said))
write_results(root, "rebound", "Rebound on 100, 150 and 170 deg walls (beyond the paper)", rows, text, figs,
              summary=" ".join(s[2:] for s in said))
