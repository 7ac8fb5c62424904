"""The figures of a run, from its analysis (`droptools.analysis.analyse`) and snapshots.

    fig_sequence(a, out, png)     the impact at the paper's Fig. 10 stages, coloured by cluster
    fig_spread_apex(a, out, png)  main drop's spread and heights against time (paper Fig. 13)
    fig_fragments(a, out, png)    fragments and lone particles against time
    fig_psi6(a, out, png)         |psi6| of every fluid particle in the last snapshot
    fig_spread_apex_runs([(label, a), ...], png)   Fig. 13 for several runs in one figure
    all_figures(a, out, prefix)   the four, as PREFIX-sequence.png etc.; returns the paths

Lengths in mm and times in ms when the run has [units], else reduced; times after the first
contact when there is one. fig_sequence and fig_psi6 need the per-particle data: they call
analyse(out, particles=True) when `a` has none. Needs numpy, h5py and matplotlib (Agg).
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from .analysis import analyse, mm_per_unit, ms_per_unit  # noqa: E402
from .snapshots import FLUID, WALL, read_snapshot, snapshot_paths, step_of  # noqa: E402

# Bai et al. 2015, Fig. 13: the paper's maximum spread and rebound apex (ms after contact).
PAPER_MAX_SPREAD_MS = 8.4
PAPER_APEX_MS = 29.4
MAIN_COLOUR, LONE_COLOUR, WALL_COLOUR = "C0", "k", "0.6"
FRAGMENT_COLOURS = ("C1", "C2", "C3", "C4", "C5", "C6", "C8", "C9")
PAPER_COLOUR, LIFT_OFF_LS, SECOND_CONTACT_LS = "0.35", "-.", (0, (3, 1, 1, 1, 1, 1))


# ---- units and times ----

def _units(a):
    """(mm or 1, length label, ms or 1, time unit label)."""
    mm, ms = mm_per_unit(a), ms_per_unit(a)
    return (mm or 1.0, "mm" if mm else "reduced", ms or 1.0, "ms" if ms else "reduced")


def _t0(a):
    return a["run"].get("first_contact_time")


def _time_axis(a):
    """(function: run time -> plotted time, axis label)."""
    _, _, ms, tl = _units(a)
    t0 = _t0(a)
    if t0 is None:
        return (lambda t: t * ms), f"time ({tl})"
    return (lambda t: (t - t0) * ms), f"time after first contact ({tl})"


def _wall_top(a):
    w = a["run"].get("wall")
    return w["top"] if w else 0.0


def _com_height(a, main):
    c = main["com"]
    return (c[1] - _wall_top(a)) if isinstance(c, (list, tuple)) else c


def _particles(a, out):
    if a["snapshots"] and all("particles" in s for s in a["snapshots"]):
        return a
    return analyse(out, particles=True)


def _files(out):
    return {step_of(p): p for p in snapshot_paths(out)}


def per_particle(values, kind, fill):
    """A per-particle JSON list as an array over the snapshot's rows (it may list every row,
    or the fluid particles only)."""
    v = np.array([fill if x is None else x for x in values], dtype=float)
    if len(v) == len(kind):
        return v
    if len(v) == int((kind == FLUID).sum()):
        full = np.full(len(kind), fill, dtype=float)
        full[kind == FLUID] = v
        return full
    raise ValueError(f"per-particle data of {len(v)} entries for a snapshot of {len(kind)} rows")


def _marker(ax_width_in, span, spacing=0.8):
    d = ax_width_in * 72 * spacing / max(span, 1e-9)
    return float(np.clip(d * d, 0.05, 30.0))


def _box(x, keep):
    if not keep.any():
        return np.full(2, np.inf), np.full(2, -np.inf)
    return x[keep, :2].min(axis=0), x[keep, :2].max(axis=0)


def _save(fig, png_path, dpi):
    """Lay out, write and close a figure; its path."""
    fig.tight_layout()
    fig.savefig(png_path, dpi=dpi)
    plt.close(fig)
    return png_path


def _frame(panels, a, pad=0.06, reach=0.4):
    """The view box (reduced) over all panels: the main drop (cluster 0) everywhere, the
    fragments (clusters > 0) only within `reach` times the main drop's largest extent of
    it (a fragment thrown far would shrink the drop to a dot), and the wall's top rows.
    panels: [(positions, cluster per row, fluid mask)]."""
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    for x, cl, f in panels:
        l, h = _box(x, f & (cl == 0))
        lo, hi = np.minimum(lo, l), np.maximum(hi, h)
    if not np.isfinite(lo).all():
        for x, cl, f in panels:
            l, h = _box(x, f)
            lo, hi = np.minimum(lo, l), np.maximum(hi, h)
    grow = reach * (hi - lo).max()
    inner_lo, inner_hi = lo - grow, hi + grow
    for x, cl, f in panels:
        near = f & (cl > 0) & np.all((x[:, :2] >= inner_lo) & (x[:, :2] <= inner_hi), axis=1)
        l, h = _box(x, near)
        lo, hi = np.minimum(lo, l), np.maximum(hi, h)
    w = a["run"].get("wall")
    if w:
        lo[1] = min(lo[1], w["bottom_row"])
    span = hi - lo
    return lo - pad * span.max(), hi + pad * span.max()


def _outside(x, cl, f, lo, hi):
    """How many fragments have their centre outside the view."""
    inside = np.all((x[:, :2] >= lo) & (x[:, :2] <= hi), axis=1)
    return sum(1 for c in np.unique(cl[f & (cl > 0)]) if not inside[f & (cl == c)].mean() > 0.5)


# ---- a. the sequence (paper Fig. 10) ----

def stages(a):
    """(label, the run's own time) of the impact stages that exist in the analysis: first
    contact, maximum spread, recoil (the smallest spread after it, before lift-off), lift-off,
    apex, second contact, second maximum spread, end. [] without a first contact."""
    t0, m, snaps = _t0(a), a["main_drop"], a["snapshots"]
    if t0 is None or not snaps:
        return []
    out = [("first contact", t0)]
    if m.get("max_spread_time") is not None:
        t_max = t0 + m["max_spread_time"]
        out.append(("maximum spread", t_max))
        stop = t0 + (m["lift_off_time"] if m.get("lift_off_time") is not None else np.inf)
        after = [s for s in snaps if t_max < s["time"] < stop and s.get("main")]
        if after:
            out.append(("recoil (smallest spread)", min(after, key=lambda s: s["main"]["spread"])["time"]))
    for name, key in (("lift-off", "lift_off"), ("apex", "apex"), ("second contact", "second_contact"),
                      ("second maximum spread", "second_max_spread")):
        if m.get(f"{key}_time") is not None:
            out.append((name, t0 + m[f"{key}_time"]))
    out.append(("end", snaps[-1]["time"]))
    return out


def fig_sequence(analysis, out_dir, png_path, panels=8):
    """Snapshots at the impact's stages (or `panels` evenly spaced without a first contact),
    wall particles grey, fluid coloured by cluster: main drop, fragments, lone particles black."""
    a = _particles(analysis, out_dir)
    snaps = a["snapshots"]
    files = _files(out_dir)
    times = np.array([s["time"] for s in snaps])
    picks = {}
    want = stages(a)
    staged = len(want) >= 3
    if not staged:
        want = [(None, t) for t in np.linspace(times[0], times[-1], min(panels, len(times)))]
    for label, t in want:
        k = int(np.argmin(abs(times - t)))
        picks.setdefault(k, []).append(label)
    mm, ll, ms, tl = _units(a)
    t0 = _t0(a)
    frames = []
    for k, labels in sorted(picks.items()):
        s = snaps[k]
        snap = read_snapshot(files[s["step"]], ("kind", "position"))
        cl = per_particle(s["particles"]["cluster"], snap["kind"], -1).astype(int)
        frames.append((s, labels, snap["kind"], snap["position"], cl))
    lo, hi = _frame([(x, cl, kind == FLUID) for _, _, kind, x, cl in frames], a)
    span = hi - lo
    cols = 2 if len(frames) > 1 else 1
    rows = (len(frames) + cols - 1) // cols
    pw = 6.0
    ph = max(1.2, pw * span[1] / span[0]) + 0.7
    fig, axes = plt.subplots(rows, cols, figsize=(cols * pw, rows * ph), squeeze=False, sharex=True, sharey=True,
                             constrained_layout=True)
    size = _marker(pw * 0.85, span[0])
    for ax, (s, labels, kind, x, cl) in zip(axes.flat, frames):
        xs = x * mm
        view = np.all((x[:, :2] >= lo) & (x[:, :2] <= hi), axis=1)
        w = (kind == WALL) & view
        ax.scatter(xs[w, 0], xs[w, 1], s=size, c=WALL_COLOUR, linewidths=0)
        f = kind == FLUID
        colours = np.where(cl == 0, MAIN_COLOUR, LONE_COLOUR).astype(object)
        frag = f & (cl > 0)
        colours[frag] = [FRAGMENT_COLOURS[(c - 1) % len(FRAGMENT_COLOURS)] for c in cl[frag]]
        ax.scatter(xs[f, 0], xs[f, 1], s=size, c=list(colours[f]), linewidths=0)
        names = " / ".join(l for l in labels if l) if any(labels) else None
        if t0 is not None:
            when = f"{(s['time'] - t0) * ms:+.2f} {tl} after first contact"
        else:
            when = f"t = {s['time'] * ms:.2f} {tl}"
        extra = f"; {s['fragments']} fragment(s), {s['lone']} lone" if s["fragments"] or s["lone"] else ""
        away = _outside(x, cl, f, lo, hi)
        extra += f" ({away} out of view)" if away else ""
        ax.set_title((f"{names}\n" if names else "") + when + extra, fontsize=9)
        ax.set_xlim(lo[0] * mm, hi[0] * mm)
        ax.set_ylim(lo[1] * mm, hi[1] * mm)
        ax.set_aspect("equal")
        ax.set_xlabel(f"x ({ll})")
        ax.set_ylabel(f"y ({ll})")
    for ax in list(axes.flat)[len(frames):]:
        ax.axis("off")
    handles = [plt.Line2D([], [], ls="", marker="o", color=c, label=l) for c, l in
               ((MAIN_COLOUR, "main drop"), (FRAGMENT_COLOURS[0], "fragments (one colour each)"),
                (LONE_COLOUR, "lone particles"), (WALL_COLOUR, "wall particles"))]
    fig.legend(handles=handles, loc="outside lower center", ncol=4, fontsize=8)
    what = "the impact's stages (the nearest snapshots)" if staged else "evenly spaced snapshots"
    fig.suptitle(f"{a['run']['dir']}: {what}" + ("; 3D: x-y projection" if a["run"]["dimension"] == 3 else ""), fontsize=10)
    fig.savefig(png_path, dpi=80)
    plt.close(fig)
    return png_path


# ---- b. spread and apex (paper Fig. 13) ----

def _draw_spread_apex(ax_s, ax_h, a, label, colour):
    mm, _, ms, _ = _units(a)
    tx, _ = _time_axis(a)
    snaps = [s for s in a["snapshots"] if s.get("main")]  # a snapshot without fluid has no main drop
    t = np.array([tx(s["time"]) for s in snaps])
    line, = ax_s.plot(t, [s["main"]["spread"] * mm for s in snaps], color=colour, label=label)
    ax_h.plot(t, [s["main"]["bottom"] * mm for s in snaps], color=colour)
    ax_h.plot(t, [_com_height(a, s["main"]) * mm for s in snaps], color=colour, ls="--")
    m, t0 = a["main_drop"], _t0(a)
    if t0 is None:
        return line
    for key, marker in (("max_spread", "o"), ("second_max_spread", "s")):
        if m.get(f"{key}_time") is not None:
            ax_s.plot(m[f"{key}_time"] * ms, m[key] * mm, marker, color=colour, mfc="none")
    if m.get("apex_time") is not None:
        ax_h.plot(m["apex_time"] * ms, m["apex_height"] * mm, "^", color=colour, mfc="none")
    if m.get("apex_com_height") is not None:
        if m.get("apex_com_time") is not None:
            ax_h.plot(m["apex_com_time"] * ms, m["apex_com_height"] * mm, "v", color=colour, mfc="none")
        else:  # a binary that gives its height only: drawn over the window it is taken in
            t1 = m["second_contact_time"] if m.get("second_contact_time") is not None else tx(a["run"]["end_time"]) / ms
            ax_h.hlines(m["apex_com_height"] * mm, m["lift_off_time"] * ms, t1 * ms, color=colour, lw=1.2, ls=(0, (1, 1)))
    for key, ls in (("lift_off", LIFT_OFF_LS), ("second_contact", SECOND_CONTACT_LS)):
        if m.get(f"{key}_time") is not None:
            for ax in (ax_s, ax_h):
                ax.axvline(m[f"{key}_time"] * ms, color=colour, lw=0.7, ls=ls)
    return line


def fig_spread_apex_runs(runs, png_path, title=None):
    """Fig. 13 for several runs: runs = [(label, analysis), ...]."""
    fig, (ax_s, ax_h) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    handles = [_draw_spread_apex(ax_s, ax_h, a, label, f"C{k}") for k, (label, a) in enumerate(runs)]
    handles = handles if len(runs) > 1 else []
    a = runs[0][1]
    _, ll, _, tl = _units(a)
    _, xlabel = _time_axis(a)
    if ms_per_unit(a) and _t0(a) is not None:
        for ax in (ax_s, ax_h):
            ax.axvline(PAPER_MAX_SPREAD_MS, color=PAPER_COLOUR, lw=1.0, ls=":")
            ax.axvline(PAPER_APEX_MS, color=PAPER_COLOUR, lw=1.0, ls="--")
    ax_s.set_ylabel(f"main drop's spread ({ll})")
    ax_h.set_ylabel(f"height above the wall top ({ll})")
    ax_h.set_xlabel(xlabel)
    keys = [plt.Line2D([], [], color=PAPER_COLOUR, ls=":", lw=1.0, label=f"paper: max spread {PAPER_MAX_SPREAD_MS} ms"),
            plt.Line2D([], [], color=PAPER_COLOUR, ls="--", lw=1.0, label=f"paper: rebound apex {PAPER_APEX_MS} ms"),
            plt.Line2D([], [], color="k", ls="", marker="o", mfc="none", label="our max spread"),
            plt.Line2D([], [], color="k", ls="", marker="s", mfc="none", label="our second max spread"),
            plt.Line2D([], [], color="k", ls=LIFT_OFF_LS, lw=0.7, label="our lift-off"),
            plt.Line2D([], [], color="k", ls=SECOND_CONTACT_LS, lw=0.7, label="our second contact")]
    if not (ms_per_unit(a) and _t0(a) is not None):
        keys = keys[2:]
    ax_s.legend(handles=handles + keys, fontsize=7, loc="upper right")
    hk = [plt.Line2D([], [], color="k", label="bottom (lowest particle)"),
          plt.Line2D([], [], color="k", ls="--", label="centre of mass"),
          plt.Line2D([], [], color="k", ls="", marker="^", mfc="none", label="our apex (bottom)"),
          plt.Line2D([], [], color="k", ls="", marker="v", mfc="none", label="our apex (centre of mass)")]
    ax_h.legend(handles=hk, fontsize=7, loc="upper left")
    ax_s.set_title(title or "The main drop's spread and height (paper Fig. 13)", fontsize=10)
    return _save(fig, png_path, 110)


def fig_spread_apex(analysis, out_dir, png_path):
    """The main drop's spread, bottom height and centre-of-mass height against time, with
    the paper's 8.4 ms (max spread) and 29.4 ms (apex) and our events marked."""
    return fig_spread_apex_runs([(None, analysis)], png_path, title=f"{analysis['run']['dir']}: the main drop (paper Fig. 13)")


# ---- c. fragments ----

def fig_fragments(analysis, out_dir, png_path):
    """Fragments and lone particles against time, and the fluid outside the main drop."""
    a = analysis
    tx, xlabel = _time_axis(a)
    _, _, ms, tl = _units(a)
    snaps = a["snapshots"]
    t = np.array([tx(s["time"]) for s in snaps])
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    a1.step(t, [s["fragments"] for s in snaps], where="post", label=f"fragments (>= {a['run']['fragment_min']} particles)")
    a1.step(t, [s["lone"] for s in snaps], where="post", color="k", lw=0.8, label="lone particles")
    a1.set_ylabel("count")
    a1.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    a2.plot(t, [100 * (1 - (s["main"]["mass_fraction"] if s.get("main") else 0.0)) for s in snaps], color="C3")
    a2.set_ylabel("fluid outside the main drop (%)")
    a2.set_xlabel(xlabel)
    fr = a["fragments"]
    if fr.get("first_time") is not None:
        for ax in (a1, a2):
            ax.axvline(fr["first_time"] * ms, color="k", lw=0.6, ls=":")
        a1.plot([], [], color="k", lw=0.6, ls=":", label=f"main drop first below 99 % ({fr['first_time'] * ms:.2f} {tl})")
    a1.legend(fontsize=8)
    a1.set_title(f"{a['run']['dir']}: fragments (at most {fr['max_count']}, {fr['count']} at the end)", fontsize=10)
    return _save(fig, png_path, 110)


# ---- d. hexagonal order ----

def fig_psi6(analysis, out_dir, png_path):
    """|psi6| of every fluid particle in the last snapshot (colour bar 0..1), the main drop's
    bulk median in the title; wall particles grey."""
    a = _particles(analysis, out_dir)
    s = a["snapshots"][-1]
    snap = read_snapshot(_files(out_dir)[s["step"]], ("kind", "position"))
    kind, x = snap["kind"], snap["position"]
    psi = per_particle(s["particles"]["psi6"], kind, np.nan)
    cl = per_particle(s["particles"]["cluster"], kind, -1)
    mm, ll, ms, tl = _units(a)
    # The whole final state, fragments included: the map is about all of the liquid.
    lo, hi = _frame([(x, cl, kind == FLUID)], a, reach=10.0)
    span = hi - lo
    pw = 9.0
    fig, ax = plt.subplots(figsize=(pw, max(2.5, pw * span[1] / span[0]) + 1.2))
    size = _marker(pw * 0.8, span[0])
    view = np.all((x[:, :2] >= lo) & (x[:, :2] <= hi), axis=1)
    w = (kind == WALL) & view
    ax.scatter(x[w, 0] * mm, x[w, 1] * mm, s=size, c=WALL_COLOUR, linewidths=0)
    f = kind == FLUID
    none = f & np.isnan(psi)
    ax.scatter(x[none, 0] * mm, x[none, 1] * mm, s=size, c="0.85", linewidths=0)
    ok = f & ~np.isnan(psi)
    sc = ax.scatter(x[ok, 0] * mm, x[ok, 1] * mm, s=size, c=psi[ok], cmap="viridis", vmin=0, vmax=1, linewidths=0)
    fig.colorbar(sc, ax=ax, shrink=0.8, label="|psi6| (1: hexagonal lattice, about 0.35: random)")
    ax.set_xlim(lo[0] * mm, hi[0] * mm)
    ax.set_ylim(lo[1] * mm, hi[1] * mm)
    ax.set_aspect("equal")
    ax.set_xlabel(f"x ({ll})")
    ax.set_ylabel(f"y ({ll})")
    med = (s.get("main") or {}).get("psi6_median")
    what = f"median |psi6| of the main drop's bulk {med:.2f}" if med is not None else "|psi6| not computed (3D)"
    ax.set_title(f"{a['run']['dir']}: hexagonal order in the last snapshot (t = {s['time'] * ms:.2f} {tl})\n{what}", fontsize=9)
    return _save(fig, png_path, 100)


def all_figures(analysis, out_dir, prefix):
    """The four figures as PREFIX-sequence.png, -spread-apex.png, -fragments.png, -psi6.png."""
    a = _particles(analysis, out_dir)
    made = []
    for name, fn in (("sequence", fig_sequence), ("spread-apex", fig_spread_apex), ("fragments", fig_fragments),
                     ("psi6", fig_psi6)):
        made.append(fn(a, out_dir, f"{prefix}-{name}.png"))
    return made
