"""Shared helpers of the validation analyses (scripts/validate/*.py): results.json,
verdicts, figure paths, the drop's centre radius, kinetic-energy maxima and run costs.
Snapshots, diagnostics.csv and the analysis JSON come from the droptools package
(scripts/droptools). Needs numpy, h5py and matplotlib: scripts/prelude.sh makes .venv.

Figures go to docs/figures/validation of the repository, or to $VALIDATE_FIGURES.
"""
import json
import os
import sys

import numpy as np

SCRIPTS = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, SCRIPTS)
REPO = os.path.dirname(SCRIPTS)
FIGURES = os.environ.get("VALIDATE_FIGURES") or os.path.join(REPO, "docs", "figures", "validation")


def verdict(ok):
    return "pass" if ok else "**miss**"


def write_results(root, case, title, rows, text="", figures=(), summary=""):
    """rows: dicts with quantity, measured, target, verdict (and optional note); summary:
    what the case found, in words with its measured numbers (report.py's discussion)."""
    path = os.path.join(root, case, "results.json")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    json.dump({"case": case, "title": title, "rows": rows, "text": text, "figures": list(figures), "summary": summary},
              open(path, "w"), indent=1)
    for r in rows:
        print(f"{case}: {r['quantity']}: {r['measured']} (target {r['target']}) {r['verdict']}")


def figure_path(name):
    os.makedirs(FIGURES, exist_ok=True)
    return os.path.join(FIGURES, name)


def centre_radius(x, rho, mass=1.0):
    """Centroid distances r, and the radius R of a disk of the drop's area at
    its centre density: R = sqrt(N m / (pi rho_c)), rho_c the mean density
    within R/2 (three fixed-point passes; m the particle mass, material.mass,
    1 unless given). Returns (r, R, rho_c)."""
    c = x.mean(axis=0)
    r = np.linalg.norm(x - c, axis=1)
    radius = 0.5 * r.max()
    for _ in range(3):
        rho_c = rho[r < 0.5 * radius].mean()
        radius = np.sqrt(len(x) * mass / (np.pi * rho_c))
    return r, radius, rho_c


def ke_maxima(t, ke, window=15.0, prominence=1.2, after=5.0):
    """Times of the kinetic-energy maxima of an oscillating drop: samples that
    are the largest within +-window time units and at least `prominence`
    times the smallest KE within that window (a ratio, since the oscillation
    decays by orders of magnitude), so the wiggles between maxima and the
    jitter of the decayed drop do not count. Works for uneven sampling
    (adaptive dt); a maximum needs a full window after it within the run."""
    found = []
    eps = 1e-9 * max(1.0, abs(t[-1]))
    for k in range(1, len(t) - 1):
        if t[k] <= after or t[k] + window > t[-1] + eps:
            continue
        lo = np.searchsorted(t, t[k] - window - eps, "left")
        hi = np.searchsorted(t, t[k] + window + eps, "right")
        seg = ke[lo:hi]
        if ke[k] == seg.max() and ke[k] >= prominence * seg.min():
            found.append(float(t[k]))
    return found


def run_cost(out):
    """Time-loop seconds, simulated end time, fluid particles and error line
    of a run (its log), its rates (fluid particle-steps/s and neighbour-list
    entries visited per second, the log's end line), plus the job's wall-clock
    and ranks (validate.sh)."""
    import re
    full = open(f"{out}.log").read()
    fluid = re.search(r"\((\d+) fluid\)", full)
    # A run stopped on SIGTERM and continued from its checkpoint (validate.sh) has both
    # parts in its log: the last part tells how it ended.
    parts = re.split(r"^error: stopped on SIGTERM.*$", full, flags=re.M)
    text = parts[-1] if parts[-1].strip() else full
    done = re.search(r"done: (\d+) steps to t = ([0-9.eE+-]+) in ([0-9.]+) s", text)
    rates = re.search(r"s; ([0-9.eE+-]+) fluid particle-steps/s, ([0-9.eE+-]+) neighbour pairs/s", text)
    err = next((l for l in text.splitlines() if l.startswith("error:")), None)
    cost = json.load(open(f"{out}.cost.json")) if os.path.exists(f"{out}.cost.json") else {}
    return dict(steps=int(done.group(1)) if done else None, end=float(done.group(2)) if done else None,
                loop_seconds=float(done.group(3)) if done else None, fluid=int(fluid.group(1)) if fluid else None,
                particle_steps_per_s=float(rates.group(1)) if rates else None,
                pairs_per_s=float(rates.group(2)) if rates else None,
                log_error=err, seconds=cost.get("seconds"), ranks=cost.get("ranks", 2))


def log_facts(out):
    """What a run's log (OUT.log) says of its units: gamma (the model's, used by [units]),
    We, Re, Bo, reduced speed U, liquid density at T0, fluid particles (None where absent)."""
    import re
    text = open(f"{out}.log").read() if os.path.exists(f"{out}.log") else ""
    num = r"([-0-9.eE+]+)"
    get = lambda pat: (lambda m: float(m.group(1)) if m else None)(re.search(pat, text))
    return dict(gamma=get(r"model gamma " + num), We=get(r"We " + num), Re=get(r"Re " + num), Bo=get(r"Bo " + num),
                U=get(r"reduced U " + num), liquid_density=get(r"liquid density at T0 = " + num),
                fluid=(lambda m: int(m.group(1)) if m else None)(re.search(r"\((\d+) fluid\)", text)))


def scene(out):
    """The run's resolved scene (OUT/scene.toml) as a dict ({} when absent)."""
    import tomllib
    path = os.path.join(out, "scene.toml")
    return tomllib.load(open(path, "rb")) if os.path.exists(path) else {}


def analysis_of(out, **kw):
    """(analysis, None), or (None, the reason) when `dropmpi analyse` refuses the run."""
    from droptools.analysis import AnalysisError, analyse
    try:
        return analyse(out, **kw), None
    except AnalysisError as e:
        return None, str(e)


def finished_run(out, **kw):
    """A run read for a results table: (analysis or None, run_cost, its wall-clock in
    minutes as text, how it ended, and the text of its first value cell when it has no
    values: the analysis refused it (a None) or it did not run to its end; else None)."""
    a, err = analysis_of(out, **kw)
    cost = run_cost(out)
    minutes = "-" if cost["seconds"] is None else f"{cost['seconds'] / 60:.1f}"
    end = ending(out, a)
    blank = f"analysis refused: {err[-100:]}" if a is None else (None if end.startswith("ran to") else "-")
    return a, cost, minutes, end, blank


def ending(out, a=None):
    """How a run ended, from its log and analysis: 'ran to X ms', 'stopped: ...', or that
    the log has no end line (the run did not finish, or is still writing)."""
    import re
    cost = run_cost(out)
    if cost["log_error"]:
        why = re.sub(r"^error: (.*?: )?(the run became unstable at )?", "", cost["log_error"])
        return "stopped: " + re.split(r" \(|; last good state", why)[0][:100]
    if cost["end"] is None:
        return "incomplete: the log has no end line (the run did not finish or is still writing)"
    if a is not None and a["run"].get("end_ms") is not None:
        return f"ran to {a['run']['end_ms']:.1f} ms"
    return f"ran to t = {cost['end']:.1f}"


def _block_markers(name):
    return (f"<!-- {name}: generated by scripts/validate/{name}.py; do not edit -->", f"<!-- end of {name} -->")


def replace_block(page, name, text):
    """Put `text` into the page as the generated block of `name`, in place of the one
    there, or at the end: two cases can share a page (docs/accuracy-cost.md)."""
    old = open(page).read() if os.path.exists(page) else ""
    begin, end = _block_markers(name)
    block = f"{begin}\n{text}\n{end}"
    if begin in old and end in old:
        new = old[:old.index(begin)] + block + old[old.index(end) + len(end):]
    else:
        new = old.rstrip("\n") + "\n\n" + block + "\n"
    open(page, "w").write(new)


def carried_blocks(page):
    """The generated blocks of other cases in a page (replace_block), to carry over when
    the page's own case rewrites it whole; "" when there are none."""
    import re
    if not os.path.exists(page):
        return ""
    found = re.findall(r"(<!-- (\w+): generated by scripts/validate/\2\.py; do not edit -->.*?<!-- end of \2 -->)",
                       open(page).read(), flags=re.S)
    return "".join("\n" + b[0] + "\n" for b in found)
