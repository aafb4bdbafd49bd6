# SPDX-License-Identifier: Apache-2.0
"""Fixed-step RK4 integration of the switched system, in three modes.

- ``paper``: closed-loop RK4 as in the paper; the switching rule is evaluated at the
  start of each step and held through it. A step that enters an obstacle ends the run
  as a collision (NOTES: fixed-step RK4 can jump into or through a disk).
- ``safe``: the same, but a step that would make any W_k <= 0, move farther than
  `safe_fraction` of the current clearance, or raise the active L_p (which the ODE
  cannot do) is rejected and retried with half the step; so no run enters an obstacle.
- ``sampled``: the nodes' pipeline. Each period the measured pose (yaw through a
  quaternion, as in Odometry) selects the subsystem and the command (zero inside the
  target), which is sent as a body-frame twist and held (zero-order hold) while RK4
  integrates the vehicle.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lbcs_ros.core.frames import body_to_command, command_to_body, measured_yaw
from lbcs_ros.core.system import System
from lbcs_ros.core.vehicles import Control, State

from .potentials import Subsystem
from .record import Run, RunBuilder

MODES = ("paper", "safe", "sampled")
_MAX_HALVINGS = 40


def rk4_step(rates: Callable[[State], State], s: State, h: float) -> State:
    """One classical Runge-Kutta step of size h."""
    k1 = rates(s)
    k2 = rates((s[0] + 0.5 * h * k1[0], s[1] + 0.5 * h * k1[1], s[2] + 0.5 * h * k1[2]))
    k3 = rates((s[0] + 0.5 * h * k2[0], s[1] + 0.5 * h * k2[1], s[2] + 0.5 * h * k2[2]))
    k4 = rates((s[0] + h * k3[0], s[1] + h * k3[1], s[2] + h * k3[2]))
    h6 = h / 6.0
    return (
        s[0] + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        s[1] + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        s[2] + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
    )


def segment_hits_obstacle(system: System, a: State, b: State) -> int:
    """Index of an obstacle the straight move a -> b enters (W_k <= 0 on it), else -1."""
    field = system.field
    if not field.has_obstacles:
        return -1
    ex, ey = b[0] - a[0], b[1] - a[1]
    cx, cy = field.ox - a[0], field.oy - a[1]
    length2 = ex * ex + ey * ey
    u = np.clip((cx * ex + cy * ey) / length2, 0.0, 1.0) if length2 > 0.0 else 0.0
    gap2 = (cx - u * ex) ** 2 + (cy - u * ey) ** 2 - field.reach**2
    hit = np.flatnonzero(gap2 <= 0.0)
    return int(hit[0]) if hit.size else -1


@dataclass(frozen=True)
class Step:
    """What happened over one output step of size dt."""

    state: State
    collided_with: int = -1
    underflow: bool = False


def sensed_state(state: State) -> State:
    """The pose as a node reads it from Odometry (yaw through a quaternion)."""
    return state[0], state[1], measured_yaw(state[2])


def sampled_command(system: System, state: State) -> tuple[Subsystem, Control]:
    """Detector and controller of the node pipeline on the pose that odometry carries.

    Like the controller node, it commands zero once the vehicle is in the target.
    """
    seen = sensed_state(state)
    sub = system.select(seen)
    if system.in_target(seen):
        return sub, (0.0, 0.0)
    return sub, system.command(seen, sub)


def plant_step(system: System, state: State, twist: tuple[float, float, float], dt: float) -> State:
    """The simulator node's step: the received twist held while RK4 integrates the vehicle."""
    vehicle = system.vehicle
    model = system.model

    def rates(s: State) -> State:
        return vehicle.rates(s, body_to_command(twist[0], twist[1], twist[2], s[2], model))

    return rk4_step(rates, state, dt)


class Integrator:
    """Advances a `System` one output step at a time in one of the three modes."""

    def __init__(self, system: System, mode: str, dt: float, safe_fraction: float = 0.5) -> None:
        if mode not in MODES:
            raise ValueError(f"mode: must be one of {', '.join(MODES)}, got {mode!r}")
        self.system = system
        self.mode = mode
        self.dt = dt
        self.safe_fraction = safe_fraction

    def control(self, state: State) -> tuple[Subsystem, Control]:
        """Subsystem and command in force over the step that starts at `state`."""
        if self.mode == "sampled":
            return sampled_command(self.system, state)
        sub = self.system.select(state)
        return sub, self.system.command(state, sub)

    def step(self, state: State, sub: Subsystem, control: Control) -> Step:
        """Advance by dt with `sub` (and, when sampled, `control`) held."""
        system = self.system
        if self.mode == "sampled":
            twist = command_to_body(control, measured_yaw(state[2]), system.model)
            new = plant_step(system, state, twist, self.dt)
        elif self.mode == "paper":
            new = rk4_step(lambda s: system.closed_loop(s, sub), state, self.dt)
        else:
            return self._safe_step(state, sub)
        return Step(new, collided_with=segment_hits_obstacle(system, state, new))

    def _safe_step(self, state: State, sub: Subsystem) -> Step:
        system = self.system

        def rates(s: State) -> State:
            return system.closed_loop(s, sub)

        # Position along the step in units of dt / 2**_MAX_HALVINGS keeps the sum exact.
        full = 1 << _MAX_HALVINGS
        done, level, s = 0, 0, state
        while done < full:
            h = self.dt / (1 << level)
            cand = rk4_step(rates, s, h)
            if self._acceptable(s, cand, sub):
                s = cand
                done += full >> level
                if level and done % (full >> (level - 1)) == 0:
                    level -= 1
            elif level < _MAX_HALVINGS:
                level += 1
            else:
                return Step(s, underflow=True)
        return Step(s)

    def _acceptable(self, s: State, cand: State, sub: Subsystem) -> bool:
        field = self.system.field
        if field.has_obstacles:
            if not bool(np.all(field.barriers(cand[0], cand[1]) > 0.0)):
                return False
            moved = math.hypot(cand[0] - s[0], cand[1] - s[1])
            if moved > self.safe_fraction * field.clearance(s[0], s[1]):
                return False
        before = field.value(s[0], s[1], sub)
        after = field.value(cand[0], cand[1], sub)
        return after <= before + 1e-12 * abs(before)


def simulate(
    system: System,
    start: State,
    dt: float,
    t_final: float,
    mode: str = "safe",
    safe_fraction: float = 0.5,
    stop_at_target: bool = True,
) -> Run:
    """Integrate from `start` until t_final, the target (if `stop_at_target`), or a failure."""
    integrator = Integrator(system, mode, dt, safe_fraction)
    builder = RunBuilder(system, mode, dt)
    steps = round(t_final / dt)
    state = (float(start[0]), float(start[1]), float(start[2]))
    for k in range(steps + 1):
        t = k * dt
        sub, control = integrator.control(state)
        builder.add(t, state, sub, control)
        if k == steps or (stop_at_target and system.in_target(state)):
            return builder.finish("reached" if system.in_target(state) else "timeout")
        result = integrator.step(state, sub, control)
        if result.underflow:
            return builder.finish("step_underflow")
        if result.collided_with >= 0:
            new = result.state
            builder.collision(t + dt, new, result.collided_with)
            return builder.finish("collision")
        state = result.state
    raise AssertionError("unreachable")
