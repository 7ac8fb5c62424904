"""The one loader of a run's diagnostics.csv (src/diagnostics.rs: one row every
output.diagnostics_every steps; the `_mm`/`_ms` columns exist when the run has [units]).

    d = load_diagnostics(out)      # {column: numpy array}; raises when missing or empty
    d = load_diagnostics(out, required=False)   # None instead

A last line cut short (a run still writing) is left out. Needs numpy.
"""
import os

import numpy as np


def load_diagnostics(out, required=True):
    """The columns of OUT/diagnostics.csv (OUT may also be the file itself) as float arrays."""
    path = out if out.endswith(".csv") else os.path.join(out, "diagnostics.csv")
    if not os.path.isfile(path):
        if required:
            raise FileNotFoundError(f"{path}: no such file (not a dropmpi output directory?)")
        return None
    with open(path) as f:
        text = f.read()
    lines = text.split("\n")
    if not text.endswith("\n"):
        lines = lines[:-1]  # the run is writing this line
    lines = [l for l in lines if l.strip()]
    if len(lines) < 2:
        if required:
            raise ValueError(f"{path}: no rows")
        return None
    head = lines[0].strip().split(",")
    rows = []
    for l in lines[1:]:
        parts = l.split(",")
        if len(parts) != len(head):
            continue
        try:
            rows.append([float(x) for x in parts])
        except ValueError:
            continue
    if not rows:
        if required:
            raise ValueError(f"{path}: no complete rows")
        return None
    a = np.array(rows, dtype=float)
    return {k: a[:, i] for i, k in enumerate(head)}
