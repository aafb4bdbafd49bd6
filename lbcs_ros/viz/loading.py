# SPDX-License-Identifier: Apache-2.0
"""`load_run`: a run from a CSV (`lbcs simulate --out`: `read_csv`), a bag folder or an
``.mcap`` file."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from lbcs_ros.core.record import COLUMNS, INT_COLUMNS, LEGACY_COLUMNS, WORLD_PREFIX, Run
from lbcs_ros.io.files import read_text
from lbcs_ros.io.limits import MAX_RUN_CSV_BYTES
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


def read_csv(path: str | Path) -> Run:
    """Read a run written by `Run.to_csv` (`lbcs simulate --out`, `lbcs bag export`).

    Raises ValueError with one line naming the file and what is wrong.
    """
    path = Path(path)
    # A regular file of bounded size: /dev/zero or a FIFO as a run is refused, not read.
    lines = read_text(path, MAX_RUN_CSV_BYTES,
                      lambda where, why: ValueError(f"{where}: {why}")).splitlines()
    world: dict[str, Any] = {}
    first = 1  # the file's line number of lines[0]
    if lines and lines[0].startswith(WORLD_PREFIX):
        try:
            world = json.loads(lines[0][len(WORLD_PREFIX):])
        except (json.JSONDecodeError, RecursionError):
            raise ValueError(f"{path}: line 1: the world comment is not valid JSON") from None
        if not isinstance(world, dict):
            raise ValueError(f"{path}: line 1: the world comment must be a JSON object "
                             f"{{...}}, got {type(world).__name__}")
        lines, first = lines[1:], 2
    header = tuple(lines[0].split(",")) if lines else ()
    names = COLUMNS if header == COLUMNS else LEGACY_COLUMNS  # before the guard's two columns
    if header != names:
        raise ValueError(f"{path}: not an lbcs run: the header must be {','.join(COLUMNS)}")
    if not any(line.strip() and not line.lstrip().startswith("#") for line in lines[1:]):
        raise ValueError(f"{path}: no rows")  # (np.loadtxt would warn, then return none)
    try:
        table = np.loadtxt(lines[1:], delimiter=",", dtype=float, ndmin=2)
    except ValueError:
        table = None
    if table is None or (table.size and table.shape[1] != len(names)):
        raise ValueError(f"{path}: {_bad_row(lines[1:], first + 1, names)}")
    if table.size == 0:
        raise ValueError(f"{path}: no rows")
    columns = {name: table[:, i] for i, name in enumerate(names)}
    for name in COLUMNS[len(names):]:
        columns[name] = np.full(len(table), math.nan)
    for name in INT_COLUMNS:
        whole = np.abs(columns[name]) < 2.0**53  # beyond, a cast to int64 is garbage
        if not np.all(whole):
            bad = int(np.flatnonzero(~whole)[0])
            raise ValueError(f"{path}: line {first + 1 + bad}: {name}: must be a whole number")
        columns[name] = columns[name].astype(np.int64)
    dt = world.get("dt", columns["t"][1] - columns["t"][0] if len(table) > 1 else 0.0)
    if isinstance(dt, bool) or not isinstance(dt, int | float):
        raise ValueError(f"{path}: line 1: world comment: dt: must be a number, got {dt!r}")
    return Run(columns, str(world.get("status", "timeout")), str(world.get("mode", "")),
               float(dt), world={k: v for k, v in world.items()
                                 if k not in ("status", "mode", "dt")})


def _bad_row(rows: list[str], line: int, names: tuple[str, ...] = COLUMNS) -> str:
    """The first row that is not a number per column: ``line 3: 3 cells, not 13 (no theta)``."""
    for n, text in enumerate(rows, start=line):
        if not text.strip() or text.lstrip().startswith("#"):  # np.loadtxt skips these
            continue
        cells = text.split(",")
        if len(cells) != len(names):
            missing = f" (no {names[len(cells)]})" if len(cells) < len(names) else ""
            return f"line {n}: {len(cells)} cells, not {len(names)}{missing}"
        for name, cell in zip(names, cells, strict=True):
            try:
                float(cell)
            except ValueError:
                return f"line {n}: {name}: not a number: {cell[:40]!r}"
    return f"line {line}: bad rows"
