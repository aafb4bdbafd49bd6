# SPDX-License-Identifier: Apache-2.0
"""The scenario's `moving_obstacles` (issue 20): disks at a constant velocity, or round a
closed loop of waypoints at a speed (`lbcs_ros.core.motion`).

```yaml
moving_obstacles:
  - {radius: 0.4, position: [x, y], velocity: [vx, vy]}     # constant velocity
  - {radius: 0.4, waypoints: [[x, y], [x, y]], speed: 0.3}   # a closed loop at a speed
```
"""

from __future__ import annotations

import math
from typing import Any

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.motion import MovingObstacle
from lbcs_ros.io.checks import kind
from lbcs_ros.scenario.schema import CHECKS

KEYS = ("radius", "position", "velocity", "waypoints", "speed")
_LINEAR = {"radius", "position", "velocity"}
_LOOP = {"radius", "waypoints", "speed"}


def parse_moving(value: Any, robot_radius: float,
                 start: tuple[float, float]) -> tuple[MovingObstacle, ...]:
    """The `moving_obstacles` list, each entry checked (one line naming the field). A disk
    that covers the start at t = 0 is refused: the run would begin inside it."""
    if value is None:
        return ()
    if not isinstance(value, list):
        raise ScenarioError("moving_obstacles", f"must be a list of disks, got {kind(value)}")
    out = []
    for i, item in enumerate(value):
        where = f"moving_obstacles[{i}]"
        m = CHECKS.mapping(item, where)
        CHECKS.keys(m, KEYS, where)
        keys = set(m)
        if keys not in (_LINEAR, _LOOP):
            raise ScenarioError(where, "must be {radius, position, velocity} (constant "
                                "velocity) or {radius, waypoints, speed} (a closed loop), "
                                f"got keys {sorted(keys)}")
        radius = CHECKS.number(m["radius"], f"{where}.radius")
        if not radius > 0.0:
            raise ScenarioError(f"{where}.radius", f"must be > 0, got {radius:g}")
        if keys == _LINEAR:
            px, py = CHECKS.numbers(m["position"], f"{where}.position", 2)
            vx, vy = CHECKS.numbers(m["velocity"], f"{where}.velocity", 2)
            obstacle = MovingObstacle(radius, position=(px, py), velocity=(vx, vy))
        else:
            points = m["waypoints"]
            if not isinstance(points, list) or len(points) < 2:
                raise ScenarioError(f"{where}.waypoints", "must be a list of at least two "
                                    f"[x, y], got {kind(points)}")
            loop = tuple(tuple(CHECKS.numbers(p, f"{where}.waypoints[{n}]", 2))
                         for n, p in enumerate(points))
            for n, (a, b) in enumerate(zip(loop, loop[1:] + loop[:1], strict=True)):
                if a == b:
                    raise ScenarioError(f"{where}.waypoints[{n}]", "repeats the waypoint "
                                        "after it (a leg of length 0)")
            speed = CHECKS.number(m["speed"], f"{where}.speed")
            if speed < 0.0:
                raise ScenarioError(f"{where}.speed", f"must be >= 0, got {speed:g}")
            obstacle = MovingObstacle(radius, waypoints=loop, speed=speed)  # type: ignore[arg-type]
        ox, oy = obstacle.start()
        gap = math.hypot(start[0] - ox, start[1] - oy) - radius - robot_radius
        if not gap > 0.0:
            raise ScenarioError(where, f"covers the start at t = 0 (gap {gap:.3g} m to the "
                                "robot's disk); move it or the start")
        out.append(obstacle)
    return tuple(out)


def moving_mapping(moving: tuple[MovingObstacle, ...]) -> list[dict[str, Any]]:
    """`moving_obstacles` as the file writes it (`parse_moving` reads it back)."""
    out: list[dict[str, Any]] = []
    for o in moving:
        if o.waypoints:
            out.append({"radius": o.radius, "waypoints": [list(p) for p in o.waypoints],
                        "speed": o.speed})
        else:
            out.append({"radius": o.radius, "position": list(o.position),
                        "velocity": list(o.velocity)})
    return out


def crossing_obstacles(start: tuple[float, float], target: tuple[float, float], count: int,
                       speed: tuple[float, float], radius: tuple[float, float],
                       robot_speed: float, robot_radius: float,
                       seed: int) -> list[dict[str, Any]]:
    """`count` disks at constant velocity that cross the straight way from `start` to
    `target`, as `moving_obstacles` entries, drawn from `seed`.

    Disk i crosses the way at the fraction u ~ U[0.2, 0.9] of it, at the time t_c ~
    U[0.5, 1.5] u D / robot_speed (D the way's length: about when a robot at `robot_speed`
    gets there), heading within 45 degrees of the way's normal (either side), at a speed
    ~ U[speed] and a radius ~ U[radius]; it starts at t = 0 where that puts it, redrawn
    (up to 100 times) while it would cover the start then, at least a robot radius clear.
    """
    import numpy as np

    rng = np.random.default_rng(seed)
    sx, sy = start
    ex, ey = target[0] - sx, target[1] - sy
    way = math.hypot(ex, ey)
    ux, uy = ex / way, ey / way
    out: list[dict[str, Any]] = []
    for _ in range(count):
        for _attempt in range(100):
            u = rng.uniform(0.2, 0.9)
            tc = rng.uniform(0.5, 1.5) * u * way / robot_speed
            turn = rng.uniform(-0.25 * math.pi, 0.25 * math.pi) + (
                0.5 * math.pi if rng.random() < 0.5 else -0.5 * math.pi)
            c, s = math.cos(turn), math.sin(turn)
            dx, dy = c * ux - s * uy, s * ux + c * uy
            v = rng.uniform(*speed)
            r = rng.uniform(*radius)
            px, py = sx + u * ex - v * tc * dx, sy + u * ey - v * tc * dy
            if math.hypot(px - sx, py - sy) - r - robot_radius > robot_radius:
                break
        out.append({"radius": float(r), "position": [float(px), float(py)],
                    "velocity": [float(v * dx), float(v * dy)]})
    return out
