# SPDX-License-Identifier: Apache-2.0
"""`load_run`: a run from a CSV (`lbcs simulate --out`), a bag folder or an ``.mcap`` file."""

from __future__ import annotations

from pathlib import Path

from lbcs_ros.core.record import Run, read_csv
from lbcs_ros.viz.errors import PlotError

EXPORTER = "lbcs_ros.bag.export"


def is_bag(path: Path) -> bool:
    """A bag is a rosbag2 folder or a single ``.mcap`` file."""
    return path.is_dir() or path.suffix.lower() == ".mcap"


def load_run(path: str | Path) -> Run:
    """Read a run to plot. Raises PlotError (one line) for input that cannot be read."""
    path = Path(path)
    if not path.exists():
        raise PlotError(f"{path}: no such file or folder")
    if is_bag(path):
        return _from_bag(path)
    try:
        return read_csv(path)
    except ValueError as exc:
        raise PlotError(str(exc)) from None


def _from_bag(path: Path) -> Run:
    # Imported here: the exporter is optional (and written elsewhere); CSVs need none of it.
    try:
        from lbcs_ros.bag.export import bag_to_run
    except ImportError as exc:
        why = "" if exc.name in (EXPORTER, "lbcs_ros.bag") else f" ({exc})"
        raise PlotError(f"{path}: reading bags needs {EXPORTER}{why}") from None
    try:
        run = bag_to_run(path)
    except Exception as exc:  # any failure of the exporter is "cannot read", not a traceback
        reason = str(exc) or type(exc).__name__
        if not (isinstance(exc, ValueError) or type(exc).__name__ == "BagError"):
            reason = f"{type(exc).__name__}: {reason}"
        raise PlotError(reason if str(path) in reason else f"{path}: {reason}") from None
    if not isinstance(run, Run):
        raise PlotError(f"{path}: {EXPORTER}.bag_to_run returned {type(run).__name__}, "
                        "not a Run")
    return run
