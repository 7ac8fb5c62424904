"""What a run did, from `dropmpi analyse OUT --json [--particles]` (docs/analysis.md).

    a = analyse(out)                  # the JSON as a dict, cached in OUT/analysis.json
    a = analyse(out, particles=True)  # with each particle's cluster and |psi6|
    a = analyse(out, fresh=True)      # ignore the cache

Every criterion (clusters, main drop, events, fragments, film, order, contact angle, run
checks) is the binary's; this module only runs it, caches its answer and words it
(`events`, `impact_summary`). The cache is recomputed when a snapshot, scene.toml or
diagnostics.csv of the run, or the binary, is newer than it, when particles are asked for
and the cache has none, or with fresh=True. DROPTOOLS_CACHE=0 in the environment reads
and writes no cache.

The binary: $DROPMPI_BIN, else target/release/dropmpi of the repository this package is in,
else `dropmpi` on PATH; the first of them that has the `analyse` subcommand (a study may
pin DROPMPI_BIN to a copy built before it existed). Needs numpy only through its callers.
"""
import glob
import json
import os
import shutil
import subprocess
import tempfile

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CACHE = "analysis.json"
_found = {}


class AnalysisError(RuntimeError):
    """`dropmpi analyse` could not be run, or refused the directory (its error line)."""


def _has_analyse(path):
    if path in _found:
        return _found[path]
    try:
        r = subprocess.run([path, "analyse", "--help"], capture_output=True, text=True, timeout=60)
        ok = "dropmpi analyse" in (r.stdout + r.stderr)  # its usage line
    except (OSError, subprocess.SubprocessError):
        ok = False
    _found[path] = ok
    return ok


def find_binary():
    """The dropmpi binary that runs `analyse` (see the module's text)."""
    candidates = []
    if os.environ.get("DROPMPI_BIN"):
        candidates.append(("$DROPMPI_BIN", os.environ["DROPMPI_BIN"]))
    candidates.append(("the repository's build", os.path.join(REPO, "target", "release", "dropmpi")))
    on_path = shutil.which("dropmpi")
    if on_path:
        candidates.append(("PATH", on_path))
    tried = []
    for where, path in candidates:
        if not (os.path.isfile(path) and os.access(path, os.X_OK)):
            tried.append(f"{path} ({where}): not an executable file")
        elif not _has_analyse(path):
            tried.append(f"{path} ({where}): has no `analyse` subcommand (built before it)")
        else:
            return path
    if not on_path:
        tried.append("no dropmpi on PATH")
    raise AnalysisError("no dropmpi binary with `dropmpi analyse`: " + "; ".join(tried) +
                        " (build it: cargo build --release)")


def _newest_input(out):
    paths = glob.glob(os.path.join(out, "snapshots", "snap_*.h5"))
    paths += [os.path.join(out, n) for n in ("scene.toml", "diagnostics.csv")]
    return max((os.path.getmtime(p) for p in paths if os.path.exists(p)), default=0.0)


def _has_particles(a):
    return all("particles" in s for s in a.get("snapshots", []))


def _cached(out, binary, particles):
    path = os.path.join(out, CACHE)
    if not os.path.isfile(path):
        return None
    stamp = os.path.getmtime(path)
    if stamp < _newest_input(out) or stamp < os.path.getmtime(binary):
        return None
    try:
        a = json.load(open(path))
    except (OSError, ValueError):
        return None
    if particles and not _has_particles(a):
        return None
    return a


def _store(out, text):
    try:
        fd, tmp = tempfile.mkstemp(prefix=".analysis.", suffix=".json", dir=out)
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, os.path.join(out, CACHE))
    except OSError:
        pass  # a directory we may not write: no cache


def analyse(out, particles=False, fresh=False, rest_speed=None):
    """`dropmpi analyse OUT --json [--particles] [--rest-speed V]` as a dict (docs/analysis.md)."""
    if not os.path.isdir(out):
        raise AnalysisError(f"{out}: not a directory")
    binary = find_binary()
    use_cache = os.environ.get("DROPTOOLS_CACHE", "1") != "0" and rest_speed is None
    if use_cache and not fresh:
        a = _cached(out, binary, particles)
        if a is not None:
            return a
    cmd = [binary, "analyse", out, "--json"] + (["--particles"] if particles else [])
    if rest_speed is not None:
        cmd += ["--rest-speed", str(rest_speed)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        err = next((l for l in r.stderr.splitlines() if l.startswith("error:")), r.stderr.strip()[-500:])
        raise AnalysisError(f"{' '.join(cmd)}: exit {r.returncode}: {err}")
    try:
        a = json.loads(r.stdout)
    except ValueError as e:
        raise AnalysisError(f"{' '.join(cmd)}: its output is not JSON ({e})") from None
    if use_cache:
        _store(out, r.stdout)
    return a


# ---- wording: events and the run's units, from the JSON ----

def mm_per_unit(a):
    """mm per reduced length of the run (None without [units])."""
    u = a["run"].get("units")
    return u["length_m"] * 1e3 if u else None


def ms_per_unit(a):
    """ms per reduced time of the run (None without [units])."""
    u = a["run"].get("units")
    return u["time_s"] * 1e3 if u else None


# (name, key prefix in main_drop, size key in reduced units or None)
EVENTS = (
    ("first contact", None, None),
    ("maximum spread", "max_spread", "max_spread"),
    ("lift-off", "lift_off", None),
    ("apex", "apex", "apex_height"),
    ("second contact", "second_contact", None),
    ("second maximum spread", "second_max_spread", "second_max_spread"),
)


def events(a):
    """The main drop's events in order: dicts with name, time (reduced, after the first
    contact), ms (after the first contact; None without units), at (the run's own reduced
    time), size (reduced: spread, or the apex's bottom height) and size_mm; an event that
    does not happen within the run has time None. Empty without a first contact."""
    run, m = a["run"], a["main_drop"]
    t0 = run.get("first_contact_time")
    if t0 is None:
        return []
    tu, lu = ms_per_unit(a), mm_per_unit(a)
    found = []
    for name, key, size in EVENTS:
        t = 0.0 if key is None else m.get(f"{key}_time")
        s = None if size is None else m.get(size)
        found.append(dict(name=name, time=t, at=None if t is None else t0 + t,
                          ms=None if t is None or tu is None else t * tu,
                          size=s, size_mm=None if s is None or lu is None else s * lu))
    return found


def densest(a):
    """The densest fluid particle the binary saw: over the snapshots (checks) and over the
    diagnostics rows (budget, between snapshots) when there is one."""
    b = a.get("budget") or {}
    return max(a["checks"]["max_density"], b.get("max_density", float("-inf")))


def _when(a, t):
    tu = ms_per_unit(a)
    return f"{t * tu:.2f} ms" if tu else f"t {t:.1f}"


def _length(a, x):
    lu = mm_per_unit(a)
    return f"{x * lu:.2f} mm" if lu else f"{x:.2f}"


def _pct(f):
    return f"{100 * f:.0f} %" if f >= 0.01 else f"{100 * f:.1f} %"


def impact_summary(a):
    """One sentence of what the main drop did, from the events (times after the first
    contact), e.g. "...; the main drop (76 % of the fluid) lifts off at 21.64 ms; ...; at the
    end a fragment of 24 % is on the wall; ...". Never says "no lift-off" when the main drop
    lifts off."""
    run, m, fr = a["run"], a["main_drop"], a["fragments"]
    end = _when(a, run["end_time"] - (run.get("first_contact_time") or 0.0))
    if run.get("first_contact_time") is None:
        return f"the drop does not touch the wall within the run (it ends at {_when(a, run['end_time'])})"
    parts = []
    if m.get("max_spread_time") is not None:
        parts.append(f"maximum spread {_length(a, m['max_spread'])} at {_when(a, m['max_spread_time'])} after first contact")
    if fr.get("first_time") is not None:
        parts.append(f"the main drop first loses more than 1 % of the fluid at {_when(a, fr['first_time'])}")
    if m.get("lift_off_time") is None:
        parts.append(f"the main drop does not lift off within the run (which ends {end} after first contact)")
    else:
        share = m.get("lift_off_mass_fraction")
        share = f" ({_pct(share)} of the fluid)" if share is not None else ""
        parts.append(f"the main drop{share} lifts off at {_when(a, m['lift_off_time'])}")
        if m.get("apex_time") is not None:
            parts.append(f"the main drop's bottom rises to {_length(a, m['apex_height'])} above the wall at {_when(a, m['apex_time'])}")
            if m.get("apex_mass_fraction") is not None and m.get("lift_off_mass_fraction") is not None \
                    and m["apex_mass_fraction"] < m["lift_off_mass_fraction"] - 0.005:
                parts.append(f"(by then {_pct(m['apex_mass_fraction'])} of the fluid)")
        else:
            parts.append("the main drop does not fall back within the run (no apex)")
        if m.get("second_contact_time") is not None:
            parts.append(f"the main drop touches again at {_when(a, m['second_contact_time'])}")
            if m.get("second_max_spread_time") is not None:
                parts.append(f"and spreads to {_length(a, m['second_max_spread'])} at {_when(a, m['second_max_spread_time'])}")
    # Where the other pieces are at the end: on the wall (their lowest particle within the
    # wall's interaction range, the contact rule of docs/analysis.md) or off it.
    rng = (run.get("wall") or {}).get("interaction_range")
    others = a["snapshots"][-1].get("clusters", [])[1:] if a["snapshots"] else []
    if others and rng is not None:
        on = [c for c in others if c["bottom"] < rng]
        off = [c for c in others if c["bottom"] >= rng]
        said = []
        for group, where in ((on, "on the wall"), (off, "off the wall")):
            if len(group) == 1:
                said.append(f"a fragment of {_pct(group[0]['mass_fraction'])} is {where}")
            elif group:
                said.append(f"{len(group)} fragments (together {_pct(sum(c['mass_fraction'] for c in group))}) are {where}")
        parts.append("at the end " + " and ".join(said))
    if fr.get("max_count"):
        parts.append(f"at most {fr['max_count']} fragment(s) at once, {fr['count']} at the end; "
                     f"at most {_pct(fr['max_mass_fraction'])} of the fluid outside the main drop")
    elif fr.get("max_mass_fraction"):
        parts.append(f"no fragment; at most {_pct(fr['max_mass_fraction'])} of the fluid outside the main drop (lone particles)")
    else:
        parts.append("the drop stays in one piece")
    text = "; ".join(parts)
    return text.replace("; and spreads", " and spreads").replace("; (by then", " (by then")
