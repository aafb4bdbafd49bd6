# SPDX-License-Identifier: Apache-2.0
"""The nodes' messages as plain numbers (`Streams`), and the `Run` they make (`assemble_run`).

The monitor node and `lbcs bag export` collect the same streams; a run rebuilt from them
has the columns of a simulated one (`lbcs_ros.core.record`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lbcs_ros.core.frames import body_to_command
from lbcs_ros.core.guard import motion_clearance
from lbcs_ros.core.integration import held_moving_contact
from lbcs_ros.core.record import Run, run_from_table
from lbcs_ros.core.switching import landmark_at, wrap
from lbcs_ros.core.system import System


@dataclass
class Streams:
    """The nodes' messages as plain numbers, in arrival order, ready to become a `Run`.

    odom: (stamp_ns, x, y, yaw); commands: (stamp_ns or None, linear.x, linear.y,
    angular.z); landmarks: (stamp_ns, x, y) with NaN for none; subsystems, lyapunov and
    guard_scales (lbcs/guard_scale; none in bags recorded before it): one value per command.
    """

    odom: list[tuple[int, float, float, float]] = field(default_factory=list)
    commands: list[tuple[int | None, float, float, float]] = field(default_factory=list)
    landmarks: list[tuple[int, float, float]] = field(default_factory=list)
    subsystems: list[int] = field(default_factory=list)
    lyapunov: list[float] = field(default_factory=list)
    guard_scales: list[float] = field(default_factory=list)


def assemble_run(system: System, streams: Streams, status: str, mode: str,
                 world: dict[str, Any]) -> Run:
    """One row per odometry message, paired with the command that answered it.

    Stamped commands pair by stamp; plain Twist commands (and the subsystem and Lyapunov
    values, which carry no stamp) pair by order, which is exact in lockstep, where every
    odom is answered once and in order. The action landmark pairs by stamp. A row's
    held_clearance is over the motion of its command held until the next odom (exact,
    `motion_clearance`); its guard_scale is lbcs/guard_scale's (NaN where none).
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
        system.place_moving(stamp * 1e-9)  # the moving disks where they were then
        clearance = system.field.clearance(x, y)
        held = clearance
        if cmd is not None and i + 1 < len(streams.odom):
            after, car = streams.odom[i + 1], system.model == "car"
            held = motion_clearance(system.still_obstacles, car, system.law.eta, x, y, yaw,
                                    control[0], control[1], (after[0] - stamp) * 1e-9)
            if system.moving:  # over the step to the next odom, as the sampled loop
                held = min(held, held_moving_contact(
                    system.field.data.obstacles, system.motion, car, stamp * 1e-9,
                    after[0] * 1e-9, x, y, yaw, after[1], after[2],
                    yaw + wrap(after[3] - yaw))[2])
        scale = streams.guard_scales[k] if 0 <= k < len(streams.guard_scales) else math.nan
        rows.append((stamp * 1e-9, x, y, yaw, control[0], control[1], steer, p, landmark, lyap,
                     clearance, held, scale))
    run = run_from_table(np.array(rows, dtype=float), status, mode, 0.0)
    t = run["t"]
    run.dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    run.world = world
    return run
