"""The steps of scripts/scaling.sh that read and write files (docs/scaling.md).

    scaling.py watch DIAGNOSTICS.csv          exit 0 once the spread has recoiled 5 % from its maximum
    scaling.py keep-checkpoint RUN_DIR        copy RUN_DIR/checkpoint.h5 to RUN_DIR/checkpoints/STEP.h5
    scaling.py locate ANALYSIS.json RUN_DIR SECONDS CHECKPOINT   the max-spread snapshot, as JSON;
                                              the kept checkpoint nearest it copied to CHECKPOINT
    scaling.py cost-end CHECKPOINT.h5 STEPS   an end time about STEPS steps after the checkpoint
    scaling.py quiet MAX_SECONDS              wait until the machine is mostly idle; print the idle share
    scaling.py costs COST_DIR SECONDS         the measured costs (logs of the cost runs, ping-*.json)
    scaling.py report ROOT DOC.md FIGURE.png SECONDS REUSE   docs/scaling.md and its figure
"""

import csv
import datetime
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import time

# The recoil `dropmpi analyse` needs to call a spread the first maximum (src/analysis/events.rs).
RECOIL = 0.05
# Efficiency below which the doc says a decomposition has stopped scaling (issue 16's 60 %).
THRESHOLD = 0.60
# The configuration of the verdict.
VERDICT_FACTOR, VERDICT_CORES = 7, 256


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


# ---- the impact run ----

def watch(diagnostics):
    """0 (stop) once the spread, having grown 20 % past its start, fell RECOIL below its maximum."""
    rows = read_csv(diagnostics)
    spread = [float(r["spread_diameter"]) for r in rows if r.get("spread_diameter")]
    if not spread:
        return 1
    best = max(spread)
    k = spread.index(best)
    recoiled = best > 1.2 * spread[0] and min(spread[k:]) < (1 - RECOIL) * best
    print(f"scaling: spread {spread[-1]:.2f} at step {rows[-1]['step']}, maximum {best:.2f}"
          f"{' (recoiled: stopping)' if recoiled else ''}", file=sys.stderr)
    return 0 if recoiled else 1


def keep_checkpoint(run):
    """A copy of the latest checkpoint under its step (the solver writes it to a .tmp file and
    renames it, so the file copied is always whole)."""
    import h5py

    path = os.path.join(run, "checkpoint.h5")
    if not os.path.exists(path):
        return
    try:
        with h5py.File(path, "r") as f:
            step = int(f.attrs["step"])
    except OSError:
        return
    kept = os.path.join(run, "checkpoints", f"{step:08d}.h5")
    if not os.path.exists(kept):
        shutil.copyfile(path, kept + ".tmp")
        os.replace(kept + ".tmp", kept)


def locate(analysis_path, run, seconds, checkpoint_out):
    a = json.load(open(analysis_path))
    main = a["main_drop"]
    t = main["max_spread_time"]
    if t is None:
        sys.exit("scaling: dropmpi analyse found no maximum spread")
    snap = min(a["snapshots"], key=lambda s: abs(s["time"] - t))
    last = a["snapshots"][-1]
    status_path = os.path.join(run, "run-status")
    status = open(status_path).read().strip() if os.path.exists(status_path) else ""
    # The cost runs start from the kept checkpoint nearest the maximum.
    folder = os.path.join(run, "checkpoints")
    kept = sorted(int(n[:-3]) for n in os.listdir(folder) if n.endswith(".h5") and n[:-3].isdigit())
    if not kept:
        sys.exit(f"scaling: no checkpoint was kept in {folder}")
    nearest = min(kept, key=lambda k: abs(k - snap["step"]))
    shutil.copyfile(os.path.join(folder, f"{nearest:08d}.h5"), checkpoint_out)
    shutil.rmtree(folder)
    doc = {
        "snapshot": os.path.join(run, "snapshots", f"snap_{snap['step']:08d}.h5"),
        "step": snap["step"], "time": snap["time"], "max_spread": main["max_spread"],
        "n_fluid": snap["n_fluid"], "top": snap["main"]["top"], "bottom": snap["main"]["bottom"],
        "last_step": last["step"], "last_time": last["time"], "last_spread": last["main"]["spread"],
        "checkpoint_step": nearest, "run_seconds": int(seconds), "status": status,
    }
    print(json.dumps(doc, indent=2))


def cost_end(checkpoint, steps):
    import h5py

    with h5py.File(checkpoint, "r") as f:
        t, dt = float(f.attrs["time"]), float(f.attrs["dt"])
    print(repr(t + steps * dt))


def idle_share(seconds=3.0):
    """The share of the machine's CPU time idle over `seconds` (/proc/stat)."""
    def sample():
        fields = [int(v) for v in open("/proc/stat").readline().split()[1:]]
        return fields[3] + fields[4], sum(fields)
    i0, t0 = sample()
    time.sleep(seconds)
    i1, t1 = sample()
    return (i1 - i0) / max(1, t1 - t0)


def quiet(max_seconds):
    """Wait until at most a quarter of the machine is busy, or `max_seconds`; print the idle share."""
    start = time.time()
    idle = idle_share()
    while idle < 0.75 and time.time() - start < float(max_seconds):
        time.sleep(10)
        idle = idle_share()
    print(f"{idle:.2f}")


# ---- the costs ----

PARTS = {
    "communication": "communication", "search": "neighbour search", "pass1": r"pass 1 \(densities\)",
    "pass2": r"pass 2 \(heat flux\)", "pass3": r"pass 3 \(forces\)", "output": r"output \([^)]*\)",
    "rest": "integration and the rest",
}


def parse_log(path):
    text = open(path).read()
    idle = re.search(r"machine idle before the run: ([\d.]+)", text)
    m = re.search(r"(\d+) particles \((\d+) fluid\)", text)
    n, fluid = int(m.group(1)), int(m.group(2))
    m = re.search(r"done: (\d+) steps to t = \S+ in ([\d.]+) s; ([\d.e+-]+) fluid particle-steps/s, "
                  r"([\d.e+-]+) neighbour pairs/s", text)
    steps, wall, pairs_rate = int(m.group(1)), float(m.group(2)), float(m.group(4))
    line = re.search(r"time per part \(rank 0\): (.*)", text).group(1)
    share = {}
    for key, name in PARTS.items():
        s = re.search(name + r" ([\d.]+)%", line)
        share[key] = float(s.group(1)) / 100 if s else 0.0
    attraction = re.search(r"of pass 3, the attraction ([\d.]+)%", line)
    terms = re.search(r"attraction: ([\d.e+-]+) pair terms per step", text)
    if not (attraction and terms):
        sys.exit(f"{path}: no attraction timer or pair terms in the log; has src/run/progress.rs changed?")
    m = re.search(r"rebuilt (\d+) times in \d+ steps; load imbalance \(max/mean busy time over ranks\) ([\d.]+)",
                  text)
    ranks = int(re.search(r"dimension 3, (\d+) rank", text).group(1))
    busy = wall * (share["search"] + share["pass1"] + share["pass2"] + share["pass3"])
    search = wall * share["search"]
    # pairs/s counts every force evaluation of the run since its set-up:
    # Simulation::new evaluates once, and once more after the first
    # rebalance on more than one rank; the timers count the loop only.
    setup_evaluations = 1 if ranks == 1 else 2
    entries = pairs_rate * wall / (steps + setup_evaluations)
    return {
        "ranks": ranks, "n": n, "fluid": fluid, "steps": steps, "wall": wall,
        "step_s": wall / steps, "busy_s": busy / steps, "search_s": search / steps,
        "passes_s": (busy - search) / steps, "comm_s": wall * share["communication"] / steps,
        "rest_s": wall * share["rest"] / steps, "entries_per_step": entries,
        "attraction_s": wall * float(attraction.group(1)) / 100 / steps, "terms_per_step": float(terms.group(1)),
        "rebuilds_per_step": int(m.group(1)) / steps, "busy_imbalance": float(m.group(2)),
        "idle_before": float(idle.group(1)) if idle else None,
    }


def costs(cost_dir, seconds):
    logs = {}
    for name in sorted(os.listdir(cost_dir)):
        m = re.match(r"(\dx\d)-(\d+)\.log$", name)
        if m:
            logs.setdefault(m.group(1), []).append(parse_log(os.path.join(cost_dir, name)))
    # Other work on the shared cores only slows a run: each configuration's
    # fastest repeat is the best measure of its cost.
    measured = {c: min(runs, key=lambda r: r["step_s"]) | {
        "repeats": len(runs), "step_s_all": sorted(r["step_s"] for r in runs)} for c, runs in logs.items()}
    one, two_threads = measured["1x1"], measured["1x2"]
    # The model's work: 1 per particle (fluid or wall) plus the list entries,
    # for every part of the busy time but the attraction, which is priced
    # per pair term (each pair once inside a thread block).
    seconds_per_term = one["attraction_s"] / one["terms_per_step"]
    seconds_per_work = (one["busy_s"] - one["attraction_s"]) / (one["entries_per_step"] + one["n"])

    def one_thread_busy(r):
        return seconds_per_work * (r["entries_per_step"] + r["n"]) + seconds_per_term * r["terms_per_step"]

    # Amdahl: busy(2 threads) = busy of its work on one thread x (f + (1 - f) / 2),
    # with the terms 2 threads compute (the pairs across their blocks twice).
    serial_fraction = min(1.0, max(0.0, 2 * two_threads["busy_s"] / one_thread_busy(two_threads) - 1))
    pings = [json.load(open(os.path.join(cost_dir, n))) for n in sorted(os.listdir(cost_dir))
             if n.startswith("ping-")]
    sizes = [row["bytes"] for row in pings[0]["exchange"]]
    seconds_at = {b: min(p["exchange"][k]["seconds"] for p in pings) for k, b in enumerate(sizes)}
    # Least squares t = a + b * bytes over the messages of 256 KiB and more
    # (halo exchanges of the large cases are megabytes).
    big = [b for b in sizes if b >= 1 << 18]
    mean_b = sum(big) / len(big)
    mean_t = sum(seconds_at[b] for b in big) / len(big)
    slope = sum((b - mean_b) * (seconds_at[b] - mean_t) for b in big) / sum((b - mean_b) ** 2 for b in big)
    doc = {
        "seconds_per_work": seconds_per_work,
        "seconds_per_attraction_term": seconds_per_term,
        "busy_serial_fraction": serial_fraction,
        "seconds_per_particle": one["rest_s"] / one["n"],
        "latency": seconds_at[sizes[0]],
        "seconds_per_byte": slope,
        "reduction_latency": min(p["reduction_seconds"] for p in pings),
        "rebuilds_per_step": one["rebuilds_per_step"],
        "count_exchange_seconds": min(p["count_exchange_seconds"] for p in pings),
        "exchange_seconds": {str(b): seconds_at[b] for b in sizes},
        "measured": measured,
        "idle_before": [r["idle_before"] for runs in logs.values() for r in runs],
        "seconds": int(seconds),
    }
    print(json.dumps(doc, indent=2))


# ---- the report ----

def fmt_n(n):
    n = float(n)
    return f"{n / 1e6:.2f}M" if n >= 1e6 else f"{n / 1e3:.0f}k"


def pct(x):
    return f"{100 * float(x):.0f} %"


def minutes(s):
    s = int(s)
    return f"{s // 60} min {s % 60:02d} s" if s >= 60 else f"{s} s"


def best_split(rows, decomposition, factor, cores, key="efficiency"):
    """The ranks x threads split of `cores` with the highest efficiency (None when none exists)."""
    cands = [r for r in rows if r["decomposition"] == decomposition and int(r["factor"]) == factor
             and int(r["cores"]) == cores]
    return max(cands, key=lambda r: float(r[key])) if cands else None


def figure(rows, factors, labels, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    all_cores = sorted({int(r["cores"]) for r in rows})
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.0), sharey=True)
    for ax, key, title in [(axes[0], "efficiency", "per-byte cost as measured (shared memory)"),
                           (axes[1], "efficiency_bytes_x10", "per-byte cost x 10")]:
        for i, m in enumerate(factors):
            for dec, style in [("slabs", "-"), ("grid", "--")]:
                pts = [(c, best_split(rows, dec, m, c, key)) for c in all_cores]
                pts = [(c, float(b[key])) for c, b in pts if b]
                ax.plot([p[0] for p in pts], [p[1] for p in pts], style, marker="o", ms=3, color=f"C{i}",
                        label=f"{labels[m]}, {'slabs' if dec == 'slabs' else 'slab grid (2 axes)'} + threads")
        ax.axhline(THRESHOLD, color="0.5", lw=0.8, ls=":")
        ax.axvline(VERDICT_CORES, color="0.7", lw=0.8, ls=":")
        ax.set_xscale("log", base=2)
        ax.set_xlabel("cores (ranks x threads, best split)")
        ax.set_title(title, fontsize=10)
        ax.set_ylim(0, 1.05)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("predicted efficiency")
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle("3D impact at its maximum spread: predicted efficiency (scripts/scaling.sh)", fontsize=11)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.savefig(path, dpi=100)


def report(root, doc_path, fig_path, seconds, reuse):
    run = json.load(open(os.path.join(root, "run.json")))
    c = json.load(open(os.path.join(root, "costs.json")))
    summary = json.load(open(os.path.join(root, "summary.json")))
    rows = read_csv(os.path.join(root, "model.csv"))
    run_rows = read_csv(os.path.join(root, "model-run.csv"))
    check = read_csv(os.path.join(root, "work-check.csv"))
    model_seconds = int(open(os.path.join(root, "model-seconds")).read())
    commit = subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True,
                            text=True).stdout.strip()
    today = datetime.date.today().isoformat()
    factors = [f["factor"] for f in summary["factors"]]
    n_of = {f["factor"]: f["n_fluid"] for f in summary["factors"]}
    labels = {m: f"{fmt_n(n_of[m])}" for m in factors}
    rank_counts = sorted({int(r["ranks"]) for r in rows})
    thread_counts = sorted({int(r["threads"]) for r in rows})
    core_counts = sorted({int(r["cores"]) for r in rows})
    figure(rows, factors, labels, fig_path)
    fig_rel = os.path.relpath(fig_path, os.path.dirname(doc_path))
    m = c["measured"]
    L = []
    w = L.append

    w("# Scaling model")
    w("")
    w(f"Generated by `scripts/scaling.sh` at commit {commit} on {today}; do not edit by hand (rerun the script;"
      " `REUSE=1` reuses the impact run and the measured costs). The numbers below come from that run of the"
      " script on this project's machine (2 cores shared with other work, so every timing is noisy).")
    w("")
    w(f"This run of the script took {minutes(seconds)}"
      + (" (with `REUSE=1`: the impact run and the cost runs were reused)" if reuse == "1" else "")
      + f". The impact run took {minutes(run['run_seconds'])} of wall-clock on 2 ranks, the cost runs and the"
      f" exchange timing {minutes(c['seconds'])}, the model {minutes(model_seconds)}.")
    w("")
    w("The question (issue 16): how far does the solver's decomposition, slabs along one axis with threads"
      " inside each rank, carry a 3D impact of 1M to 100M particles, and what would it need beyond? The model"
      " answers it with the solver's own decomposition code fed with the particles of a real impact,"
      " scaled up, and with costs measured on this machine.")
    w("")
    w("## The run")
    w("")
    w(f"`input/impact3d.toml` (a drop of {run['n_fluid']} particles at U 0.75 on a wall of"
      f" {summary['wall_parents']} particles) on 2 ranks, with a snapshot every 40 steps, stopped with SIGTERM"
      f" once its spread had recoiled {pct(RECOIL)} from the maximum (at t = {run['last_time']:.1f}, step"
      f" {run['last_step']}; the log is `out/scaling/impact3d.log`). `dropmpi analyse` puts the maximum spread,"
      f" {run['max_spread']:.2f}, at t = {run['time']:.2f} (step {run['step']}); the film there reaches"
      f" {run['top']:.1f} above the wall. That snapshot is what the model scales.")
    w("")
    w("## From the snapshot to 1M, 10M and 100M particles")
    w("")
    w(f"Every fluid particle becomes an m x m x m block of particles at the run's spacing s = {summary['spacing']:.3f}"
      " (from the mass and the median density of the snapshot's fluid) and the positions scale by m (about the"
      " fluid's centroid in x and z, and about half a spacing below its lowest particle in y, so the lowest layer"
      " keeps its height above the wall). The drop keeps its shape and its density with m^3 times the particles."
      f" Every wall particle becomes an m x m patch at the wall's spacing {summary['wall_spacing']} in its plane,"
      " at its height: the scaled drop lies on a wall m times wider with the same two rows. The children are made"
      " again at every pass, never stored.")
    w("")
    w(f"The work of a particle is what the solver balances its slab faces with (`Simulation::particle_work`): 1"
      f" plus its neighbour-list entries, the fluid particles within the list radius {summary['fluid_radius']}"
      f" (H + skin) and the wall particles within {summary['wall_radius']:.1f} (the wall's range + skin); a wall"
      " particle's is 1. The wall entries are counted exactly; the fluid ones are estimated from the particle"
      " counts of cells a quarter of the radius wide, interpolated to each particle's position (exact counts of"
      " 100M particles with about a thousand neighbours each would be 1e11 distance tests). Against exact counts"
      " of the same particles:")
    w("")
    w("| m | fluid particles | slabs | work, exact | work, estimated | imbalance, exact | imbalance, estimated |")
    w("|---|---|---|---|---|---|---|")
    for r in check:
        w(f"| {r['factor']} | {int(r['n_fluid'])} | {r['ranks']} | {int(r['work_exact']):.4e} |"
          f" {int(r['work_estimated']):.4e} ({float(r['work_estimated']) / float(r['work_exact']) - 1:+.1%}) |"
          f" {float(r['imbalance_exact']):.3f} | {float(r['imbalance_estimated']):.3f} |")
    w("")
    w("A pair of particles on different ranks is computed on both (each holds the other as a ghost), a pair on"
      " one rank once, and a pair across two thread blocks of a rank by both blocks (`PairOncePlan`). The model"
      " needs the pairs across faces for the attraction's terms: for every ghost copy, its entries times the"
      " share of its neighbours inside the receiving rank's box, the neighbours taken as spread uniformly in the"
      " ball of the list radius (`decompose::NeighbourShares`); for T threads, the rank's blocks taken as slabs across"
      " z balanced by work, each row's entries times the share of its neighbours above its block"
      " (`decompose::block_cross_share`). Against exact counts of the same particles (pairs across ranks, each"
      " counted once per side; the blocks' extra terms for 2 blocks of the busiest slab, over its terms on one"
      " thread):")
    w("")
    w("| m | ranks | slabs: pairs across ranks, exact | estimated | grid: exact | estimated |"
      " 2 blocks: extra terms, exact | estimated |")
    w("|---|---|---|---|---|---|---|---|")
    for r in check:
        def vs(a, b):
            a, b = float(r[a]), float(r[b])
            return f"{a:.4e} | {b:.4e} ({b / a - 1:+.1%})" if a > 0 else f"{a:.0f} | {b:.0f}"
        w(f"| {r['factor']} | {r['ranks']} | {vs('ghost_pairs_exact', 'ghost_pairs_estimated')} |"
          f" {vs('grid_ghost_pairs_exact', 'grid_ghost_pairs_estimated')} |"
          f" {float(r['block_cross_exact']):.2%} | {float(r['block_cross_estimated']):.2%} |")
    w("")
    w("The scaled drops (the fluid particle counts are m^3 times the run's, so near, not at, 1M, 10M and 100M):")
    w("")
    w("| m | fluid particles | wall particles | work per fluid particle | work counted in |")
    w("|---|---|---|---|---|")
    for f in summary["factors"]:
        w(f"| {f['factor']} | {f['n_fluid']:,} | {f['n_wall']:,} | {f['work_per_fluid']:.0f} |"
          f" {f['work_seconds']:.0f} s |")
    w("")
    w("## Decompositions")
    w("")
    w(f"- **Slabs** (the solver's): faces across x from `WorkHistogram::for_faces` (bins of 1/32 of the halo"
      f" width {summary['halo_width']}) and `balanced_slabs`, as `Simulation::rebalance` places them; the ghosts"
      " of every rank from `halo_plan`, the function `Decomposition::build_halo` calls.")
    w("- **Slab grid on two axes** (the solver's `SlabGrid`, src/domain/grid.rs, which a scene asks for with"
      " `decomposition.slabs_per_column`): Px columns across x, each cut into Pz slabs across z balanced by its"
      " own work (the same `balanced_slabs`), Px x Pz = P the most nearly square split, as `slabs_per_column = 0`"
      " chooses it; a particle goes as a ghost to every rank whose box, widened by the halo width, holds it. The"
      " impact's film is thin in y, so the third axis is not cut.")
    w("- **Threads**: `RowBlocks::balanced` splits the busiest rank's rows into T blocks; their imbalance enters"
      " the compute time, and the attraction's pairs across the blocks (computed by both) its terms.")
    w("")
    w(f"Per ghost and step the solver sends {summary['values_per_ghost']:.2f} values of 8 bytes (positions and"
      f" velocities, 6; the {summary['declared'][0]} values pass 1 declares; the ghost record of a rebuild step"
      f" instead of the update, {c['rebuilds_per_step']:.3f} rebuilds per step) in {summary['exchanges']:.2f}"
      f" exchanges, and {summary['collectives']:.2f} small collectives (the end-of-step reduction, the count"
      " exchanges of a rebuild, the rebalance).")
    w("")
    w("## Costs measured on this machine")
    w("")
    k = m["1x1"]["repeats"]
    idle = [v for v in c["idle_before"] if v is not None]
    w(f"Short runs ({m['1x1']['steps']:.0f} steps) restarted from the impact run's checkpoint nearest the maximum"
      f" spread (step {run['checkpoint_step']}), each configuration {k} times in turn, and the solver's exchange"
      " (`Domain::exchange` with known counts, as every halo update) timed between two ranks by"
      " `dropmpi-scaling ping`, as often. Other work on the shared cores only slows a run, so every cost is taken"
      " from the fastest repeat; each run first waited (up to 5 minutes) for the machine to be at least 75 % idle"
      + (f" (it was {statistics.median(idle):.0%} idle, median, {min(idle):.0%} at worst)." if idle else ".")
      + " The step times of the repeats, in ms: "
      + "; ".join(f"{cf} " + ", ".join(f"{t * 1e3:.0f}" for t in m[cf]["step_s_all"]) for cf in ["1x1", "1x2", "2x1"])
      + ".")
    w("")
    w("| cost | value | from |")
    w("|---|---|---|")
    w(f"| busy time but the attraction, per unit of work | {c['seconds_per_work'] * 1e9:.2f} ns | 1 rank x 1 thread:"
      " search, densities and the short part of the forces over the list entries visited"
      f" ({m['1x1']['entries_per_step'] / m['1x1']['fluid']:.0f} per fluid particle) |")
    w(f"| the attraction, per pair term | {c['seconds_per_attraction_term'] * 1e9:.2f} ns | 1 x 1: its timer over"
      f" the pair terms the solver counted ({m['1x1']['terms_per_step'] / m['1x1']['fluid']:.0f} per fluid"
      f" particle; {m['1x1']['attraction_s'] / m['1x1']['busy_s']:.0%} of the busy time) |")
    w(f"| busy time threads do not share, f | {c['busy_serial_fraction']:.3f} | 1 x 2 against its work on one"
      f" thread: {m['1x2']['busy_s'] * 1e3:.0f} against {m['1x1']['busy_s'] * 1e3:.0f} ms per step on 1 x 1, the"
      f" 1 x 2 run computing {m['1x2']['terms_per_step'] / m['1x1']['terms_per_step'] - 1:+.1%} pair terms |")
    w(f"| rest of a step per particle (not threaded) | {c['seconds_per_particle'] * 1e9:.1f} ns | 1 x 1:"
      " integration, state checks, per owned particle |")
    w(f"| latency per message | {c['latency'] * 1e6:.2f} us | a two-rank exchange of one value |")
    w(f"| per byte | {c['seconds_per_byte'] * 1e9:.3f} ns ({1 / c['seconds_per_byte'] / 1e9:.2f} GB/s) |"
      " two-rank exchanges of 256 KiB to 16 MiB, least squares |")
    w(f"| small collective, per stage | {c['reduction_latency'] * 1e6:.2f} us | the end-of-step reduction on 2"
      " ranks |")
    w("")
    w(f"On 2 threads the neighbour search ran {m['1x1']['search_s'] / m['1x2']['search_s']:.2f} times as fast as on"
      f" one and the passes {m['1x1']['passes_s'] / m['1x2']['passes_s']:.2f} times (the lists were rebuilt every"
      f" {1 / c['rebuilds_per_step']:.1f} steps); f is their mix, and what keeps threads from replacing ranks"
      " one for one.")
    w("")
    w("**The per-byte cost is measured through shared memory between two processes on one node.** A cluster's"
      " interconnect differs: its bandwidth per rank is the node's link shared by all the ranks on it, and its"
      " latency is larger; the columns with the per-byte cost x 10 and x 100 show how much the answer depends on"
      " it. Threads beyond 2 are not measured here (2 cores): the model extends f by Amdahl's law, and the memory"
      " bandwidth a many-core node shares among its threads is not in it.")
    w("")
    w("The model (`src/scaling/cost.rs`): compute(r) = (c_work work(r) + c_pair terms(r) (1 + x_T)) (f + (1 - f)"
      " lambda_T / T) + c_rest owned(r), with terms(r) the attraction's pair terms (each pair of the rank's own"
      " particles once, each pair with a ghost once: a pair across a face is computed on both sides) and x_T the"
      " share of terms the pairs across T thread blocks add; comm(r) = exchanges x latency x partners(r) + c_byte x bytes(r); step = max compute + max comm"
      " + collectives x latency x log2 P (the code overlaps no communication with computing, and every exchange"
      " waits for the slowest rank). Efficiency = the same particles' time on one core over (cores x step).")
    w("")
    w("These costs also go to `src/scaling/measured_costs.json`: `dropmpi check SCENE --cores C` predicts every"
      " split of C cores, with every grid of its ranks, with them and names the fastest (`src/scaling/advice.rs`; docs/cluster.md, \"Choosing"
      " ranks and threads\").")
    w("")
    w("Against the measured cost runs (the model fed with the cost run's last snapshot, exact work):")
    w("")
    w("| ranks x threads | measured ms/step | predicted ms/step | measured communication ms/step |"
      " predicted ms/step | pair terms per step, counted | predicted |")
    w("|---|---|---|---|---|---|---|")
    for config in ["1x1", "1x2", "2x1"]:
        ranks, threads = map(int, config.split("x"))
        p = [r for r in run_rows if r["decomposition"] == "slabs" and int(r["ranks"]) == ranks
             and int(r["threads"]) == threads]
        if not p:
            continue
        p = p[0]
        # One rank: its terms with the blocks' extra; more: every rank's (the log's sum).
        terms = (float(p["terms_busiest"]) * (1 + float(p["block_cross"])) if ranks == 1
                 else float(p["terms_total"]))
        w(f"| {ranks} x {threads} | {m[config]['step_s'] * 1e3:.0f} | {float(p['step']) * 1e3:.0f} |"
          f" {m[config]['comm_s'] * 1e3:.1f} | {float(p['communication']) * 1e3:.1f} |"
          f" {m[config]['terms_per_step']:.4e} | {terms:.4e} ({terms / m[config]['terms_per_step'] - 1:+.1%}) |")
    w("")
    w("The measured communication includes waiting for the other rank (its busy time was"
      f" {m['2x1']['busy_imbalance']:.3f} of the mean) and the packing of the fields; the rest of the step includes"
      " the end-of-step reduction.")
    w("")
    w("## Results")
    w("")
    w("For each particle count and number of cores, the best split into ranks x threads (P = 16 to 1024 ranks,"
      " T = 1 to 16 threads): the predicted efficiency with the measured costs and with the per-byte cost x 10,"
      " the ghost ratio (ghosts over owned particles, all ranks), the work imbalance (max/mean over ranks) and"
      " the halo bytes the busiest rank receives per step.")
    w("")
    w("| particles | cores | slabs: P x T | efficiency | x10 bytes | ghosts/owned | imbalance | MB/step |"
      " grid: Px x Pz x T | efficiency | x10 bytes | ghosts/owned | MB/step |")
    w("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for mf in factors:
        for cores in [c_ for c_ in core_counts if c_ in (16, 64, 256, 1024, 4096, 16384)]:
            s = best_split(rows, "slabs", mf, cores)
            g = best_split(rows, "grid", mf, cores)
            if not s:
                continue
            line = (f"| {labels[mf]} | {cores} | {s['ranks']} x {s['threads']} | {pct(s['efficiency'])} |"
                    f" {pct(s['efficiency_bytes_x10'])} | {float(s['ghost_ratio_mean']):.2f} |"
                    f" {float(s['imbalance']):.3f} | {float(s['ghost_bytes_max']) / 1e6:.1f} |")
            if g:
                line += (f" {g['px']} x {g['pz']} x {g['threads']} | {pct(g['efficiency'])} |"
                         f" {pct(g['efficiency_bytes_x10'])} | {float(g['ghost_ratio_mean']):.2f} |"
                         f" {float(g['ghost_bytes_max']) / 1e6:.1f} |")
            else:
                line += " | | | | |"
            w(line)
    w("")
    w(f"![predicted efficiency against cores]({fig_rel})")
    w("")
    w("Solid: the solver's slabs with the best thread count; dashed: the slab grid on two axes with the best"
      " thread count; dotted lines: 60 % and 256 cores.")
    w("")
    for mf in factors:
        w(f"### {labels[mf]} particles (m = {mf}): every rank count")
        w("")
        w("Per rank count P: the ghost ratio (mean over ranks, and the most ghosts of any rank over a mean"
          " rank's owned particles), the halo MB per step of the busiest rank, its exchange partners, the work"
          " imbalance, and the efficiency with one thread per rank and with the best T.")
        w("")
        w("| P | slabs: ghosts/owned mean, max | MB/step | partners | imbalance | eff. T=1 | best T: eff. |"
          " grid Px x Pz: ghosts/owned | MB/step | partners | imbalance | eff. T=1 | best T: eff. |")
        w("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for P in rank_counts:
            cells = []
            for dec in ["slabs", "grid"]:
                rs = [r for r in rows if r["decomposition"] == dec and int(r["factor"]) == mf
                      and int(r["ranks"]) == P]
                if not rs:
                    cells.append(" | | | | | |" if dec == "grid" else "")
                    continue
                t1 = [r for r in rs if int(r["threads"]) == 1][0]
                b = max(rs, key=lambda r: float(r["efficiency"]))
                ratio = f"{float(t1['ghost_ratio_mean']):.2f}, {float(t1['ghost_ratio_max']):.2f}"
                if dec == "grid":
                    ratio = f"{t1['px']} x {t1['pz']}: {float(t1['ghost_ratio_mean']):.2f}"
                cells.append(f" {ratio} | {float(t1['ghost_bytes_max']) / 1e6:.1f} | {t1['partners_max']} |"
                             f" {float(t1['imbalance']):.3f} | {pct(t1['efficiency'])} |"
                             f" {b['threads']}: {pct(b['efficiency'])} |")
            w(f"| {P} |" + "".join(cells))
        w("")
    # ---- sensitivity and conclusions ----
    vs = best_split(rows, "slabs", VERDICT_FACTOR, VERDICT_CORES)
    vg = best_split(rows, "grid", VERDICT_FACTOR, VERDICT_CORES)
    w(f"### Sensitivity: {labels[VERDICT_FACTOR]} particles on {VERDICT_CORES} cores")
    w("")
    w("The best split of each decomposition under each variant of the costs:")
    w("")
    w("| costs | slabs: P x T | efficiency | grid: Px x Pz x T | efficiency |")
    w("|---|---|---|---|---|")
    for key, name in [("efficiency", "as measured"), ("efficiency_bytes_x10", "per-byte x 10"),
                      ("efficiency_bytes_x100", "per-byte x 100"), ("efficiency_latency_x10", "latency x 10"),
                      ("efficiency_threads_loss5", "threads 5 % slower per doubling")]:
        s = best_split(rows, "slabs", VERDICT_FACTOR, VERDICT_CORES, key)
        g = best_split(rows, "grid", VERDICT_FACTOR, VERDICT_CORES, key)
        w(f"| {name} | {s['ranks']} x {s['threads']} | {pct(s[key])} | {g['px']} x {g['pz']} x {g['threads']} |"
          f" {pct(g[key])} |")
    w("")
    w("## Conclusions")
    w("")
    for mf in factors:
        ok = [cc for cc in core_counts if best_split(rows, "slabs", mf, cc)
              and float(best_split(rows, "slabs", mf, cc)["efficiency"]) >= THRESHOLD]
        ok_g = [cc for cc in core_counts if best_split(rows, "grid", mf, cc)
                and float(best_split(rows, "grid", mf, cc)["efficiency"]) >= THRESHOLD]
        fastest = min((best_split(rows, "slabs", mf, cc) for cc in core_counts if best_split(rows, "slabs", mf, cc)),
                      key=lambda r: float(r["step"]))
        fastest_g = min((best_split(rows, "grid", mf, cc) for cc in core_counts if best_split(rows, "grid", mf, cc)),
                        key=lambda r: float(r["step"]))
        stop = max(ok) if ok else None
        beyond = [cc for cc in core_counts if stop and cc > stop]
        text = f"- **{labels[mf]} particles**: slabs plus threads stay at or above {pct(THRESHOLD)} up to "
        text += (f"{stop} cores" if stop else "no core count in the range (16 and up)")
        if beyond:
            nxt = best_split(rows, "slabs", mf, beyond[0])
            text += (f" ({nxt['ranks']} x {nxt['threads']} at {beyond[0]} cores: {pct(nxt['efficiency'])}, ghosts"
                     f" {float(nxt['ghost_ratio_mean']):.1f} per owned particle)")
        text += (f"; their shortest step is {float(fastest['step']) * 1e3:.0f} ms on {fastest['cores']} cores"
                 f" ({fastest['ranks']} x {fastest['threads']}). The slab grid on two axes stays at or above"
                 f" {pct(THRESHOLD)} up to {max(ok_g) if ok_g else 'no core count in the range'}"
                 + (" cores" if ok_g else "")
                 + f", shortest step {float(fastest_g['step']) * 1e3:.0f} ms on {fastest_g['cores']} cores.")
        w(text)
    w("")
    below = float(vs["efficiency"]) < THRESHOLD
    w(f"- **The issue's case, {labels[VERDICT_FACTOR]} particles on {VERDICT_CORES} cores**: slabs with the best"
      f" split ({vs['ranks']} ranks x {vs['threads']} threads) are predicted at {pct(vs['efficiency'])}"
      f" ({'below' if below else 'at or above'} {pct(THRESHOLD)}; {pct(vs['efficiency_bytes_x10'])} with the"
      f" per-byte cost x 10), the slab grid at {pct(vg['efficiency'])} ({vg['px']} x {vg['pz']} x"
      f" {vg['threads']}). "
      + ("By the issue's rule a second axis is needed for this case, and the solver has it: a scene with"
         " `decomposition.slabs_per_column = 0` (or the Pz of the table) runs on the grid, bit for bit the same"
         " results as slabs (docs/parallel.md)." if below else
         "By the issue's rule no new decomposition is needed for this case: the solver's slabs are enough"
         f" ({vs['ranks']} x {vs['threads']}), though not by much, and not on an interconnect much slower per byte"
         " than this machine's shared memory."))
    w("")
    def row(dec, mf, P, T=1):
        return [r for r in rows if r["decomposition"] == dec and int(r["factor"]) == mf and int(r["ranks"]) == P
                and int(r["threads"]) == T][0]

    ext = {f["factor"]: f["fluid_extent"] for f in summary["factors"]}
    vP = int(vs["ranks"])
    sl, gr = row("slabs", VERDICT_FACTOR, vP), row("grid", VERDICT_FACTOR, vP)
    f_ = c["busy_serial_fraction"]
    speed = {T: 1 / (f_ + (1 - f_) / T) for T in thread_counts}
    w(f"- **Why slabs stop**: a slab's ghosts are the particles within a halo width ({summary['halo_width']}) of"
      " its two faces, whatever its thickness, so the ghost ratio grows with the number of slabs across the same"
      f" extent. At {labels[VERDICT_FACTOR]} particles the film is {ext[VERDICT_FACTOR][0]:.0f} wide; {vP} slabs"
      f" are {ext[VERDICT_FACTOR][0] / vP:.1f} wide on average, and hold {float(sl['ghost_ratio_mean']):.2f}"
      f" ghosts per owned particle (the {gr['px']} x {gr['pz']} grid: {float(gr['ghost_ratio_mean']):.2f}); the"
      f" busiest rank receives {float(sl['ghost_bytes_max']) / 1e6:.1f} MB per step"
      f" ({float(gr['ghost_bytes_max']) / 1e6:.1f}) from {sl['partners_max']} ranks ({gr['partners_max']}); and the"
      " faces, on bins of 1/32 halo, leave the work"
      f" {float(sl['imbalance']):.3f} out of balance ({float(gr['imbalance']):.3f}).")
    search_2 = m["1x1"]["search_s"] / m["1x2"]["search_s"]
    passes_2 = m["1x1"]["passes_s"] / m["1x2"]["passes_s"]
    worst = (f"the neighbour search threads worst, {search_2:.2f}x on 2 threads" if search_2 < passes_2
             else f"the passes thread worst in this run, {passes_2:.2f}x on 2 threads")
    w(f"- **Threads** carry slabs to more cores without thinner slabs, but the measured f = {f_:.3f} ({worst})"
      " makes a rank of T threads only "
      + ", ".join(f"{speed[T]:.2f}" for T in thread_counts if T > 1)
      + " times as fast as one thread for T = " + ", ".join(str(T) for T in thread_counts if T > 1)
      + ": the best split uses few threads until the slabs are very thin, and many threads cost as much"
      " efficiency as the thin slabs they avoid.")
    big = max(rank_counts)
    w(f"- **Beyond**: a second axis keeps each rank's box near square in the film's plane, so its halo grows with"
      f" its perimeter, not with the count of slabs: at {big} ranks the grid holds "
      + ", ".join(f"{float(row('grid', mf, big)['ghost_ratio_mean']):.2f} against"
                  f" {float(row('slabs', mf, big)['ghost_ratio_mean']):.2f} ({labels[mf]})" for mf in factors)
      + " ghosts per owned particle. Recursive coordinate bisection (cut the longest side of each box at its work median, again and"
      " again) would do the same for any shape and any rank count, with every cut balanced, at the price of"
      " irregular neighbours; a thick film or a drop in flight would also need the third axis. The solver's"
      " exchanges already go to the halo partners only (docs/parallel.md), which is what the model counts; with"
      " thin slabs those partners grow with P (the partners columns above), with a grid they stay about 8.")
    w("")
    w("What the model leaves out: the migration's bytes at rebuilds (the few particles that change rank), the"
      " all-to-all-v over every rank that a migration still takes after the faces move (at a rebalance), whose"
      " per-call cost grows with the rank count, the neighbour search over ghost cells, the"
      " memory of the ghosts (no rows, but every field), a many-core node's shared memory bandwidth and its NIC"
      " shared by the ranks, and the output.")
    with open(doc_path, "w") as f:
        f.write("\n".join(L) + "\n")


def source_costs(costs_path, out_path):
    """The fields of `scaling::cost::Costs` from COSTS.json, and when and at which commit, for
    `dropmpi check --cores` (src/scaling/advice.rs compiles the file in)."""
    costs = json.load(open(costs_path))
    keep = ["seconds_per_work", "seconds_per_attraction_term", "busy_serial_fraction", "seconds_per_particle", "latency", "seconds_per_byte",
            "reduction_latency", "rebuilds_per_step"]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    doc = {k: costs[k] for k in keep} | {
        "written_by": "scripts/scaling.sh (docs/scaling.md, 'Costs measured on this machine')",
        "date": datetime.date.today().isoformat(), "commit": commit}
    with open(out_path, "w") as f:
        f.write(json.dumps(doc, indent=2) + "\n")


def main():
    cmd, args = sys.argv[1], sys.argv[2:]
    if cmd == "source-costs":
        return source_costs(*args)
    if cmd == "watch":
        sys.exit(watch(args[0]))
    elif cmd == "keep-checkpoint":
        keep_checkpoint(args[0])
    elif cmd == "locate":
        locate(*args)
    elif cmd == "cost-end":
        cost_end(args[0], int(args[1]))
    elif cmd == "quiet":
        quiet(args[0])
    elif cmd == "costs":
        costs(*args)
    elif cmd == "report":
        report(*args)
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
