"""The one reader of dropmpi's snapshot files (OUT/snapshots/snap_<step>.h5).

Layout (src/io/): root attributes `time`, `step`, `dimension`, `units` (text) and, when
the run has `[units]`, `length_unit_m` and `time_unit_s` (newer files may add `mass`,
`h`, `H`, `version`); datasets under /particles: id, kind, origin, position, velocity,
density, pressure, temperature, internal_energy, each possibly with a `unit` attribute.

    s = read_snapshot(path)           # every dataset, or read_snapshot(path, ("kind", "position"))
    s["position"], s.position         # numpy arrays, one row per particle, in file row order
    s.time, s.time_ms, s.step         # reduced time; ms (None without [units]); step
    s.mm, s.ms                        # mm and ms per reduced unit (None without [units])
    fluid(s), wall(s)                 # the same snapshot restricted to kind 0 / kind 1

Needs numpy and h5py.
"""
import glob
import os
import re

import numpy as np

FLUID, WALL, EXCLUDED = 0, 1, 2
FIELDS = ("id", "kind", "origin", "position", "velocity", "density", "pressure", "temperature", "internal_energy")
_STEP = re.compile(r"snap_(\d+)\.h5$")


def _plain(v):
    """An HDF5 attribute as a Python value (text decoded, scalars unwrapped)."""
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    if isinstance(v, np.ndarray):
        if v.dtype.kind == "S":
            return [x.decode("utf-8", "replace") for x in v.ravel()]
        return v.item() if v.size == 1 else v
    if isinstance(v, np.generic):
        return v.item()
    return v


class Snapshot(dict):
    """One snapshot: per-particle arrays by dataset name, plus
    path, step, time, time_ms, dimension, units (text), length_unit_m, time_unit_s,
    mm, ms (per reduced unit; None without [units]), mass, h, H, version (None when the file
    does not say), attrs (every root attribute), field_units ({dataset: its `unit` text}),
    fields (the per-particle names). Keys read as attributes too (s.position)."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None

    def rows(self):
        """The particle count (rows of the datasets read)."""
        return len(self[self["fields"][0]]) if self.get("fields") else 0


def snapshot_paths(out):
    """The snapshot files of a run directory, in step order."""
    files = glob.glob(os.path.join(out, "snapshots", "snap_*.h5"))
    return sorted(files, key=lambda p: int(_STEP.search(p).group(1)) if _STEP.search(p) else -1)


def step_of(path):
    """The step in a snapshot's file name."""
    m = _STEP.search(path)
    return int(m.group(1)) if m else None


def _meta(path, attrs):
    a = {k: _plain(v) for k, v in attrs.items()}
    lu, tu = a.get("length_unit_m"), a.get("time_unit_s")
    time = float(a["time"])
    return dict(
        path=path, attrs=a, step=int(a["step"]), time=time, dimension=int(a.get("dimension", 2)),
        units=a.get("units"), length_unit_m=lu, time_unit_s=tu,
        mm=float(lu) * 1e3 if lu else None, ms=float(tu) * 1e3 if tu else None,
        time_ms=time * float(tu) * 1e3 if tu else None,
        mass=a.get("mass"), h=a.get("h"), H=a.get("H"), version=a.get("version", a.get("format")))


def snapshot_info(path):
    """A snapshot's root attributes only (no particle data): a Snapshot without fields."""
    import h5py

    with h5py.File(path, "r") as f:
        return Snapshot(_meta(path, f.attrs), fields=(), field_units={})


def read_snapshot(path, fields=None):
    """Read one snapshot: every dataset under /particles, or only `fields`."""
    import h5py

    with h5py.File(path, "r") as f:
        if "particles" not in f:
            raise ValueError(f"{path}: no /particles group (not a dropmpi snapshot)")
        p = f["particles"]
        names = list(p.keys()) if fields is None else list(fields)
        missing = [n for n in names if n not in p]
        if missing:
            raise KeyError(f"{path}: no dataset particles/{', particles/'.join(missing)}")
        s = Snapshot(_meta(path, f.attrs))
        s["fields"] = tuple(names)
        s["field_units"] = {n: _plain(p[n].attrs["unit"]) for n in names if "unit" in p[n].attrs}
        for n in names:
            s[n] = p[n][()]
    return s


def select(snap, keep):
    """The snapshot restricted to the rows where `keep` (a boolean mask) holds."""
    s = Snapshot(snap)
    for n in snap["fields"]:
        s[n] = snap[n][keep]
    return s


def fluid(snap):
    """The fluid particles (kind 0)."""
    return select(snap, snap["kind"] == FLUID)


def wall(snap):
    """The wall particles (kind 1)."""
    return select(snap, snap["kind"] == WALL)


def excluded(snap):
    """The excluded particles (kind 2: they left the domain)."""
    return select(snap, snap["kind"] == EXCLUDED)


def length_scale(snap):
    """(factor, unit label): mm per reduced length with [units], else (1, 'reduced')."""
    return (snap["mm"], "mm") if snap.get("mm") else (1.0, "reduced")
