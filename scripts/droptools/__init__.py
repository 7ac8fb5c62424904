"""droptools: the Python side of dropmpi's analysis, one package for every script.

    snapshots    the one reader of snapshots/snap_<step>.h5 (needs h5py)
    diagnostics  the one loader of diagnostics.csv
    analysis     `dropmpi analyse OUT --json [--particles]`, cached in OUT/analysis.json:
                 every criterion (clusters, events, fragments, contact angle, checks)
                 comes from the binary (docs/analysis.md), none is computed here
    figures      the figures of a run from its analysis (needs matplotlib)

Needs numpy, h5py and matplotlib (scripts/prelude.sh makes .venv with them). Scripts
outside scripts/ find the package with

    sys.path.insert(0, "<repository>/scripts")

`figures` is not imported here (matplotlib is slow to load); import it where needed.
"""
from .analysis import (AnalysisError, analyse, densest, events, find_binary, impact_summary, mm_per_unit,  # noqa: F401
                       ms_per_unit)
from .diagnostics import load_diagnostics  # noqa: F401
from .snapshots import (EXCLUDED, FLUID, WALL, Snapshot, excluded, fluid, read_snapshot, select,  # noqa: F401
                        snapshot_info, snapshot_paths, wall)
