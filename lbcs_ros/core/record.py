# SPDX-License-Identifier: Apache-2.0
"""A run's record: the per-step table, the switching record S|p, I(S|p), and the summary."""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from lbcs_ros.core.frames import body_to_command
from lbcs_ros.core.potentials import FloatArray, ObstacleTerms, Subsystem
from lbcs_ros.core.stall import Stall, StallResponse
from lbcs_ros.core.switching import landmark_at
from lbcs_ros.core.system import System
from lbcs_ros.core.vehicles import Control, State
from lbcs_ros.files import read_text
from lbcs_ros.limits import MAX_RUN_CSV_BYTES

COLUMNS = ("t", "x", "y", "theta", "v", "w", "steering_angle", "subsystem", "landmark",
           "lyapunov", "clearance")
INT_COLUMNS = ("subsystem", "landmark")
STATUSES = ("reached", "timeout", "collision", "stalled", "step_underflow")
WORLD_PREFIX = "# lbcs_ros world: "

# I(S|p): for each subsystem p, the [start, end] sample times of its active intervals.
Intervals = dict[int, list[tuple[float, float]]]


@dataclass(frozen=True)
class Collision:
    """Where a step entered an obstacle (paper and sampled modes stop there)."""

    t: float
    x: float
    y: float
    obstacle: int


@dataclass
class Run:
    """One simulated (or recorded) run: a column per quantity, one row per step."""

    columns: dict[str, np.ndarray]
    status: str
    mode: str
    dt: float
    collision: Collision | None = None
    stall: Stall | None = None
    world: dict[str, Any] = field(default_factory=dict)
    notes: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __len__(self) -> int:
        return len(self.columns["t"])

    @property
    def reached(self) -> bool:
        return self.status == "reached"

    def switching_record(self) -> Intervals:
        """I(S|p) for each subsystem p: the [start, end] sample times it was active."""
        return switching_intervals(self["t"], self["subsystem"])

    def summary(self, target: tuple[float, float] | None = None) -> dict[str, Any]:
        """The figures `lbcs simulate` prints (with planned landmarks also `replans`)."""
        x, y = self["x"], self["y"]
        steer = self["steering_angle"]
        subs = self["subsystem"]
        tx, ty = target if target is not None else self.world.get("target", [x[-1], y[-1]])[:2]
        clear = self["clearance"]
        out = {
            "status": self.status,
            "reached": self.reached,
            "final_distance": float(math.hypot(x[-1] - tx, y[-1] - ty)),
            "time": float(self["t"][-1]),
            "steps": len(self) - 1,
            "path_length": float(np.sum(np.hypot(np.diff(x), np.diff(y)))),
            "closest_approach": float(np.min(clear)) if len(clear) else math.inf,
            "switches": int(np.count_nonzero(np.diff(subs))),
            "max_steering_angle": (float(np.nanmax(np.abs(steer)))
                                   if np.any(np.isfinite(steer)) else math.nan),
        }
        if "replans" in self.notes:  # the path rule's replans after stalls
            out["replans"] = len(self.notes["replans"])
        return out

    def to_csv(self, out: TextIO) -> None:
        """Write the table, with the world as a JSON comment on the first line."""
        out.write(WORLD_PREFIX + json.dumps({**self.world, "status": self.status,
                                              "mode": self.mode, "dt": self.dt}) + "\n")
        out.write(",".join(COLUMNS) + "\n")
        cols = [self.columns[c] for c in COLUMNS]
        fmt = ["%d" if c in INT_COLUMNS else "%.17g" for c in COLUMNS]
        for row in zip(*cols, strict=True):
            out.write(",".join(f % v for f, v in zip(fmt, row, strict=True)) + "\n")

    def csv_text(self) -> str:
        buf = io.StringIO()
        self.to_csv(buf)
        return buf.getvalue()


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
    if not lines or tuple(lines[0].split(",")) != COLUMNS:
        raise ValueError(f"{path}: not an lbcs run: the header must be {','.join(COLUMNS)}")
    if not any(line.strip() and not line.lstrip().startswith("#") for line in lines[1:]):
        raise ValueError(f"{path}: no rows")  # (np.loadtxt would warn, then return none)
    try:
        table = np.loadtxt(lines[1:], delimiter=",", dtype=float, ndmin=2)
    except ValueError:
        table = None
    if table is None or (table.size and table.shape[1] != len(COLUMNS)):
        raise ValueError(f"{path}: {_bad_row(lines[1:], first + 1)}")
    if table.size == 0:
        raise ValueError(f"{path}: no rows")
    columns = {name: table[:, i] for i, name in enumerate(COLUMNS)}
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


def _bad_row(rows: list[str], line: int) -> str:
    """The first row that is not 11 numbers: ``line 3: 3 cells, not 11 (no theta)``."""
    for n, text in enumerate(rows, start=line):
        if not text.strip() or text.lstrip().startswith("#"):  # np.loadtxt skips these
            continue
        cells = text.split(",")
        if len(cells) != len(COLUMNS):
            missing = f" (no {COLUMNS[len(cells)]})" if len(cells) < len(COLUMNS) else ""
            return f"line {n}: {len(cells)} cells, not {len(COLUMNS)}{missing}"
        for name, cell in zip(COLUMNS, cells, strict=True):
            try:
                float(cell)
            except ValueError:
                return f"line {n}: {name}: not a number: {cell[:40]!r}"
    return f"line {line}: bad rows"


def switching_intervals(t: FloatArray, subsystem: np.ndarray) -> Intervals:
    """Intervals of constant subsystem, keyed by p, in time order."""
    record: Intervals = {}
    if len(t) == 0:
        return record
    edges = np.flatnonzero(np.diff(subsystem)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges - 1, [len(t) - 1]])
    for i, j in zip(starts, ends, strict=True):
        record.setdefault(int(subsystem[i]), []).append((float(t[i]), float(t[j])))
    return dict(sorted(record.items()))


def time_decimals(dt: float) -> int:
    """Decimals needed to print multiples of dt (dt = 0.1 gives 1, as in the paper)."""
    for d in range(1, 10):
        if abs(round(dt, d) - dt) < 1e-12:
            return d
    return 9


def format_switching_record(record: Intervals, dt: float) -> str:
    """The paper's form: ``S|1 = {0.0, 416.5}, I(S|1) = {[0.0, 416.5]}``, one line per p."""
    d = time_decimals(dt)
    lines = []
    for p, intervals in record.items():
        ends = ", ".join(f"{a:.{d}f}, {b:.{d}f}" for a, b in intervals)
        spans = ", ".join(f"[{a:.{d}f}, {b:.{d}f}]" for a, b in intervals)
        lines.append(f"S|{p} = {{{ends}}}, I(S|{p}) = {{{spans}}}")
    return "\n".join(lines)


class RunBuilder:
    """Collects rows during integration; computes L_p and the clearance per row."""

    def __init__(self, system: System, mode: str, dt: float) -> None:
        self.system = system
        self.mode = mode
        self.dt = dt
        self.rows: list[tuple[float, ...]] = []
        self.collision_at: Collision | None = None
        self.stall: Stall | None = None

    def add(self, t: float, state: State, sub: Subsystem, control: Control,
            terms: ObstacleTerms | None = None) -> None:
        """One row at `state`: L_p (11)/(25) and the clearance from `terms`, which, if
        given, must be `field.obstacle_terms(x, y)` (the integrator has them already)."""
        field_ = self.system.field
        x, y, theta = state
        if terms is None:
            terms = field_.obstacle_terms(x, y)
        self.rows.append((
            t, x, y, theta, control[0], control[1], self.system.steering_angle(control),
            sub.p, sub.landmark, field_.value(x, y, sub, terms), terms.clearance,
        ))

    def collision(self, t: float, state: State, obstacle: int) -> None:
        self.collision_at = Collision(t, state[0], state[1], obstacle)

    def finish(self, status: str, responder: StallResponse | None = None) -> Run:
        table = np.array(self.rows, dtype=float).reshape(-1, len(COLUMNS))
        columns = {name: table[:, i] for i, name in enumerate(COLUMNS)}
        for name in INT_COLUMNS:
            columns[name] = columns[name].astype(np.int64)
        run = Run(columns, status, self.mode, self.dt, collision=self.collision_at,
                  stall=self.stall)
        if responder is not None:
            run.notes.update(responder.notes())  # virtual landmarks, replans, in order
        return run


@dataclass
class Streams:
    """The nodes' messages as plain numbers, in arrival order, ready to become a `Run`.

    odom: (stamp_ns, x, y, yaw); commands: (stamp_ns or None, linear.x, linear.y,
    angular.z); landmarks: (stamp_ns, x, y) with NaN for none; subsystems and lyapunov:
    one value per command.
    """

    odom: list[tuple[int, float, float, float]] = field(default_factory=list)
    commands: list[tuple[int | None, float, float, float]] = field(default_factory=list)
    landmarks: list[tuple[int, float, float]] = field(default_factory=list)
    subsystems: list[int] = field(default_factory=list)
    lyapunov: list[float] = field(default_factory=list)


def assemble_run(system: System, streams: Streams, status: str, mode: str,
                 world: dict[str, Any]) -> Run:
    """One row per odometry message, paired with the command that answered it.

    Stamped commands pair by stamp; plain Twist commands (and the subsystem and Lyapunov
    values, which carry no stamp) pair by order, which is exact in lockstep, where every
    odom is answered once and in order. The action landmark pairs by stamp.
    """
    by_stamp = {c[0]: c for c in streams.commands if c[0] is not None}
    landmark_by_stamp = {s: (x, y) for s, x, y in streams.landmarks}
    rows = []
    order = 0
    for i, (stamp, x, y, yaw) in enumerate(streams.odom):
        cmd = by_stamp.get(stamp) if by_stamp else (
            streams.commands[i] if i < len(streams.commands) else None)
        if cmd is None:
            control = (math.nan, math.nan)
        else:
            control = body_to_command(cmd[1], cmd[2], cmd[3], yaw, system.model)
            order += 1
        k = order - 1 if cmd is not None else -1
        p = streams.subsystems[k] if 0 <= k < len(streams.subsystems) else -1
        lyap = streams.lyapunov[k] if 0 <= k < len(streams.lyapunov) else math.nan
        point = landmark_by_stamp.get(stamp)
        landmark = -1
        if point is not None and not math.isnan(point[0]):
            landmark = landmark_at(system.rule, point[0], point[1])
        steer = system.steering_angle(control) if cmd is not None else math.nan
        rows.append((stamp * 1e-9, x, y, yaw, control[0], control[1], steer, p, landmark, lyap,
                     system.field.clearance(x, y)))
    table = np.array(rows, dtype=float).reshape(-1, len(COLUMNS))
    columns = {name: table[:, i] for i, name in enumerate(COLUMNS)}
    for name in INT_COLUMNS:
        columns[name] = columns[name].astype(np.int64)
    dt = float(np.median(np.diff(columns["t"]))) if len(table) > 1 else 0.0
    return Run(columns, status, mode, dt, world=world)
