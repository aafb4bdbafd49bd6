# SPDX-License-Identifier: Apache-2.0
"""A run's record: the per-step table, the switching record S|p, I(S|p), and the summary."""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np

from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.core.stall import Stall

COLUMNS = ("t", "x", "y", "theta", "v", "w", "steering_angle", "subsystem", "landmark",
           "lyapunov", "clearance", "held_clearance", "guard_scale")
LEGACY_COLUMNS = COLUMNS[:11]  # a CSV written before held_clearance and guard_scale
INT_COLUMNS = ("subsystem", "landmark")
# "blocked": the scanned loop only (runtime.scanned_run): stopped at a track's predicted disk
STATUSES = ("reached", "timeout", "collision", "stalled", "step_underflow", "blocked")
# How a run that ended with each status is told (lbcs simulate's result, the simulator's log).
VERDICTS = {"reached": "reached the target", "timeout": "did not reach the target by t_final",
            "collision": "collided", "stalled": "stalled",
            "step_underflow": "stopped: no acceptable step",
            "blocked": "stopped: a tracked disk's predicted disk reached it, no true one"}
WORLD_PREFIX = "# lbcs_ros world: "

# I(S|p): for each subsystem p, the [start, end] sample times of its active intervals.
Intervals = dict[int, list[tuple[float, float]]]


@dataclass(frozen=True)
class Collision:
    """Where a step entered an obstacle (paper and sampled modes stop there), and whose it
    was: "robot" (it moved toward the obstacle) or "struck" (a moving obstacle reached a
    robot that did not: `lbcs_ros.core.motion.struck`); "blocked" (the scanned loop's: a
    track's predicted disk, no true one, reached the robot; run status "blocked")."""

    t: float
    x: float
    y: float
    obstacle: int
    kind: str = "robot"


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
        held = self.columns.get("held_clearance")
        if held is not None and np.any(np.isfinite(held)):  # sampled: the held commands
            scale = self["guard_scale"]
            out["held_clearance"] = float(np.nanmin(held))
            out["guard_scaled"] = int(np.count_nonzero(scale < 1.0))
            out["guard_stopped"] = int(np.count_nonzero(scale == 0.0))
        if self.world.get("moving_obstacles"):  # issue 20: whose collision it was
            kind = self.collision.kind if self.collision is not None else ""
            out["collisions_robot"] = int(kind == "robot")
            out["collisions_struck"] = int(kind == "struck")
            out["blocked"] = int(self.status == "blocked")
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


def run_from_table(table: FloatArray, status: str, mode: str, dt: float) -> Run:
    """A `Run` over the rows of `table` (columns in `COLUMNS` order), ids as integers."""
    table = np.asarray(table, dtype=float).reshape(-1, len(COLUMNS))
    columns = {name: table[:, i] for i, name in enumerate(COLUMNS)}
    for name in INT_COLUMNS:
        columns[name] = columns[name].astype(np.int64)
    return Run(columns, status, mode, dt)
