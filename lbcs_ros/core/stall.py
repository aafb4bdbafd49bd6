# SPDX-License-Identifier: Apache-2.0
"""Local minima: detecting a stall, and the opt-in escape through a virtual landmark.

LbCS has local minima (the paper's Limitations). A *stall* is reported when, away from the
target, the centre's mean speed and mean gradient of L stay below thresholds for a dwell.

The escape (off by default) answers it with a temporary *virtual landmark* beside the
obstacle that holds the robot, across the line to the target, clear of every obstacle and
in plain view. Its subsystem is (25) with V_v the virtual landmark's (9), so dL/dt <= 0
between switches as for a real landmark; once the robot is within `release` of it, or
nearer the target than where it stalled by the blocker's reach, the rule takes over again.
Later attempts try the other side, then farther out; the k-th has p = -k in the run's table.
A rule that answers stalls itself (`StallResponse`, e.g. `planned.PathRule`, which replans)
is asked the same way by `integration.simulate`, which records its `notes()` in the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from lbcs_ros.core.jit import jit
from lbcs_ros.core.potentials import LyapunovField
from lbcs_ros.core.switching import (
    V_ACTIVE,
    V_ALPHA,
    V_P,
    V_RELEASE,
    V_RELEASE_DISTANCE,
    V_X,
    V_Y,
    SwitchingRule,
)

VIRTUAL_P = -1          # subsystem of the first escape; the k-th is -k (CSV `subsystem`)
VIRTUAL_LANDMARK = -2   # landmark id of the virtual landmark


@dataclass(frozen=True)
class StallSettings:
    """Thresholds of the stall test (mean speed, mean |grad L| over `dwell` seconds)."""

    speed: float = 1e-3
    gradient: float = 1e-3
    dwell: float = 5.0
    enabled: bool = True


@dataclass(frozen=True)
class Stall:
    """Where and in which subsystem the robot came to rest."""

    t: float
    x: float
    y: float
    p: int
    landmark: int


@jit
def at_rest(dx: float, dy: float, span: float, sum_f: float, sum_g: float, count: int,
            speed: float, gradient: float, dwell: float) -> bool:
    """The stall test over a window of `count` samples spanning `span` seconds: at least
    `dwell` long, the centre moved (dx, dy) less than speed * span, |mean grad L| < gradient."""
    if span < dwell:
        return False
    return math.hypot(dx, dy) < speed * span and math.hypot(sum_f, sum_g) / count < gradient


@runtime_checkable
class StallResponse(Protocol):
    """A switching rule that can answer a stall by switching (escape, replan)."""

    def on_stall(self, x: float, y: float) -> bool: ...

    def notes(self) -> dict[str, Any]: ...


@dataclass(frozen=True)
class EscapeSettings:
    """The escape strategy: off unless `enabled`; `alpha` is the virtual landmark's gain."""

    enabled: bool = False
    alpha: float = 0.1
    margin: float = 0.5
    release: float = 0.5
    attempts: int = 4


class EscapeRule:
    """A switching rule that defers to `base` except while a virtual landmark is in force.

    The kernels' `switching.select` reads the virtual landmark from `data.state`.
    """

    def __init__(self, base: SwitchingRule, field: LyapunovField, target: tuple[float, float],
                 settings: EscapeSettings) -> None:
        self.base = base
        self.field = field
        self.target = target
        self.settings = settings
        self.positions = base.positions
        state = base.data.state.copy()
        state[V_ACTIVE:] = 0.0
        # The kernels read the virtual landmark from this copy of the base rule's data.
        self.data = base.data._replace(state=state)
        self.attempts = 0
        self.escapes: list[tuple[float, float]] = []

    def on_stall(self, x: float, y: float) -> bool:
        """Put a virtual landmark in force; False when the attempts are used up."""
        if self.attempts >= self.settings.attempts:
            return False
        point = self.virtual_landmark(x, y, self.attempts)
        if point is None:
            return False
        self.attempts += 1
        self.escapes.append(point)
        k = self.blocker(x, y)
        reach = float(self.field.reach[k]) if k >= 0 else self.settings.release
        s = self.data.state
        s[V_ACTIVE], s[V_X], s[V_Y] = 1.0, point[0], point[1]
        # Each virtual landmark is a subsystem of its own: -1, -2, ... in the record.
        s[V_ALPHA], s[V_P] = self.settings.alpha, VIRTUAL_P - (self.attempts - 1)
        s[V_RELEASE] = self.settings.release
        s[V_RELEASE_DISTANCE] = math.hypot(x - self.target[0], y - self.target[1]) - reach
        return True

    def notes(self) -> dict[str, Any]:
        """For the run's record: the virtual landmarks, in order."""
        return {"escapes": list(self.escapes)}

    def blocker(self, x: float, y: float) -> int:
        """The obstacle the robot rests against (smallest clearance), or -1."""
        f = self.field
        if not f.has_obstacles:
            return -1
        return int(np.argmin(np.hypot(x - f.ox, y - f.oy) - f.reach))

    def virtual_landmark(self, x: float, y: float, attempt: int) -> tuple[float, float] | None:
        """Off to one side of the robot, across the line to the target, in plain view.

        Candidates: the position moved `out` (from the blocker's reach plus `margin` on)
        across the line to the target and `ahead` (two, one, no reach) along it, `margin`
        clear of every obstacle with a clear way to it, so its pull does not press the robot
        into them again. Attempts alternate sides, nearer first, then go farther out.
        """
        f = self.field
        tx, ty = self.target
        d = math.hypot(tx - x, ty - y)
        if d == 0.0:
            return None
        ux, uy = (tx - x) / d, (ty - y) / d
        nx, ny = -uy, ux
        k = self.blocker(x, y)
        reach = float(f.reach[k]) if k >= 0 else self.settings.release
        extra = (attempt // 2) * (reach + self.settings.margin)
        candidates = []
        for side in (1.0, -1.0):
            found = None
            for step in range(200):
                out = reach + self.settings.margin + 0.25 * step + extra
                for ahead in (2.0 * reach, reach, 0.0):
                    px = x + side * nx * out + ux * ahead
                    py = y + side * ny * out + uy * ahead
                    if (f.clearance(px, py) > self.settings.margin
                            and self._clear_way(x, y, px, py)):
                        found = (out, (px, py))
                        break
                if found:
                    break
            if found:
                candidates.append(found)
        if not candidates:
            return None
        candidates.sort()  # the nearer side first
        return candidates[attempt % len(candidates)][1]

    def _clear_way(self, x: float, y: float, px: float, py: float) -> bool:
        """The straight move from (x, y) to (px, py) keeps off every obstacle's reach."""
        f = self.field
        if not f.has_obstacles:
            return True
        ex, ey = px - x, py - y
        length2 = ex * ex + ey * ey
        cx, cy = f.ox - x, f.oy - y
        u = np.clip((cx * ex + cy * ey) / length2, 0.0, 1.0) if length2 else 0.0
        gap = np.hypot(cx - u * ex, cy - u * ey) - f.reach
        # The robot starts against the blocker; only what lies ahead of it must be clear.
        return bool(np.all((gap > 0.0) | (u == 0.0)))
