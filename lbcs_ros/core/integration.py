# SPDX-License-Identifier: Apache-2.0
"""Fixed-step RK4 integration of the switched system, in three modes.

- ``paper``: closed-loop RK4 as in the paper; the switching rule is evaluated at the
  start of each step and held through it. A step that enters an obstacle ends the run
  as a collision (NOTES: fixed-step RK4 can jump into or through a disk).
- ``safe``: the same, but a step that would make any W_k <= 0, move farther than
  `safe_fraction` of the current clearance, or raise the active L_p (which the ODE
  cannot do) is rejected and retried with half the step; so no run enters an obstacle.
  The obstacle terms of each state (W_k > 0, clearance, sum beta_k / W_k of (25)) are
  evaluated once and shared by the acceptance test and the record row.
- ``sampled``: the nodes' pipeline. Each period the measured pose (yaw through a
  quaternion, as in Odometry) selects the subsystem and the command (zero inside the
  target), which is sent as a body-frame twist and held (zero-order hold) while RK4
  integrates the vehicle. Acceleration limits (`AccelerationLimits`) act here only, on the
  change from the command of the step before (the vehicle starts at rest).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lbcs_ros.core.controllers import AccelerationLimits
from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.frames import body_to_command, command_to_body, measured_yaw
from lbcs_ros.core.potentials import LyapunovField, ObstacleTerms, Subsystem
from lbcs_ros.core.record import Run, RunBuilder
from lbcs_ros.core.stall import (
    EscapeRule,
    EscapeSettings,
    Stall,
    StallDetector,
    StallResponse,
    StallSettings,
)
from lbcs_ros.core.system import System
from lbcs_ros.core.vehicles import Control, State

MODES = ("paper", "safe", "sampled")
_MAX_HALVINGS = 40


def rk4_step(rates: Callable[[State], State], s: State, h: float,
             k1: State | None = None) -> State:
    """One classical Runge-Kutta step of size h.

    `k1`, if given, must be `rates(s)`: a caller that already has the rates at the start of
    the step (the command in force there) saves one evaluation of the field.
    """
    if k1 is None:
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
    """Index of an obstacle the straight move a -> b enters (W_k <= 0 on it), else -1.

    The point of the segment nearest o_k is a + u (b - a), u clipped to [0, 1]; the move
    enters obstacle k when that point is within r_ok + r_a of o_k, i.e. W_k (24) <= 0 there.
    """
    field = system.field
    if not field.has_obstacles:
        return -1
    if field.scalar:  # few obstacles: a loop beats numpy's per-call cost (potentials.py)
        return segment_hits_loop(field, a, b)
    return segment_hits_numpy(field, a, b)


def segment_hits_loop(field: LyapunovField, a: State, b: State) -> int:
    """`segment_hits_obstacle` as a scalar loop; the same arithmetic as the numpy one."""
    ex, ey = b[0] - a[0], b[1] - a[1]
    length2 = ex * ex + ey * ey
    for k, (ox, oy, reach2) in enumerate(field.discs):
        cx = ox - a[0]
        cy = oy - a[1]
        u = min(max((cx * ex + cy * ey) / length2, 0.0), 1.0) if length2 > 0.0 else 0.0
        gx = cx - u * ex
        gy = cy - u * ey
        if gx * gx + gy * gy - reach2 <= 0.0:
            return k
    return -1


def segment_hits_numpy(field: LyapunovField, a: State, b: State) -> int:
    """`segment_hits_obstacle` with numpy over the obstacle arrays."""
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


def sampled_command(system: System, state: State, previous: Control = (0.0, 0.0),
                    dt: float = 0.0, limits: AccelerationLimits | None = None,
                    ) -> tuple[Subsystem, Control]:
    """Detector and controller of the node pipeline on the pose that odometry carries.

    Like the controller node, it commands zero once the vehicle is in the target (not rate
    limited: stopping comes first), and otherwise limits the change from `previous`, the
    command held over the `dt` before, to `limits`.
    """
    seen = sensed_state(state)
    sub = system.select(seen)
    if system.in_target(seen):
        return sub, (0.0, 0.0)
    control = system.command(seen, sub)
    if limits is not None and limits.enabled:
        control = limits.apply(previous, control, dt, system.model)
    return sub, control


def plant_step(system: System, state: State, twist: tuple[float, float, float], dt: float) -> State:
    """The simulator node's step: the received twist held while RK4 integrates the vehicle."""
    vehicle = system.vehicle
    model = system.model

    def rates(s: State) -> State:
        return vehicle.rates(s, body_to_command(twist[0], twist[1], twist[2], s[2], model))

    return rk4_step(rates, state, dt)


class Integrator:
    """Advances a `System` one output step at a time in one of the three modes."""

    def __init__(self, system: System, mode: str, dt: float, safe_fraction: float = 0.5,
                 limits: AccelerationLimits | None = None) -> None:
        if mode not in MODES:
            raise ValueError(f"mode: must be one of {', '.join(MODES)}, got {mode!r}")
        if limits is not None and limits.enabled and mode != "sampled":
            key = "limits.max_accel" if limits.max_accel > 0.0 else "limits.max_decel"
            raise ScenarioError(key, f"only with integration.mode: sampled, not {mode} (a rate "
                                "limit acts between the commands of a sampled loop)")
        self.limits = limits
        # The command held over the last sampled step (the vehicle starts at rest).
        self.previous: Control = (0.0, 0.0)
        self.system = system
        self.mode = mode
        self.dt = dt
        self.safe_fraction = safe_fraction
        # The last (state, sub, control) that `control` returned: its command is the first
        # RK4 stage of the step from that state, reused when `step` gets the same objects.
        self._last: tuple[State, Subsystem, Control] | None = None
        # Obstacle terms of the last two states (a safe step's start and candidate).
        self._terms: list[tuple[float, float, ObstacleTerms]] = []

    def control(self, state: State) -> tuple[Subsystem, Control]:
        """Subsystem and command in force over the step that starts at `state`."""
        if self.mode == "sampled":
            return sampled_command(self.system, state, self.previous, self.dt, self.limits)
        sub = self.system.select(state)
        control = self.system.command(state, sub)
        self._last = (state, sub, control)
        return sub, control

    def obstacle_terms(self, state: State) -> ObstacleTerms:
        """`field.obstacle_terms` of `state`, evaluated once per state (24)-(25)."""
        x, y = state[0], state[1]
        for cx, cy, terms in self._terms:
            if cx == x and cy == y:
                return terms
        terms = self.system.field.obstacle_terms(x, y)
        self._terms = [self._terms[-1], (x, y, terms)] if self._terms else [(x, y, terms)]
        return terms

    def _first_stage(self, state: State, sub: Subsystem, control: Control) -> State | None:
        """k1 = closed_loop(state, sub) from the command `control` returned, else None.

        Only for the very objects `control` returned, so a caller passing another command
        gets the step it got before.
        """
        last = self._last
        if last is not None and last[0] is state and last[1] is sub and last[2] is control:
            return self.system.vehicle.rates(state, control)
        return None

    def step(self, state: State, sub: Subsystem, control: Control) -> Step:
        """Advance by dt with `sub` (and, when sampled, `control`) held."""
        system = self.system
        if self.mode == "sampled":
            self.previous = control
            twist = command_to_body(control, measured_yaw(state[2]), system.model)
            new = plant_step(system, state, twist, self.dt)
        elif self.mode == "paper":
            new = rk4_step(lambda s: system.closed_loop(s, sub), state, self.dt,
                           k1=self._first_stage(state, sub, control))
        else:
            return self._safe_step(state, sub, self._first_stage(state, sub, control))
        return Step(new, collided_with=segment_hits_obstacle(system, state, new))

    def _safe_step(self, state: State, sub: Subsystem, k1: State | None = None) -> Step:
        system = self.system

        def rates(s: State) -> State:
            return system.closed_loop(s, sub)

        # Position along the step in units of dt / 2**_MAX_HALVINGS keeps the sum exact.
        full = 1 << _MAX_HALVINGS
        done, level, s = 0, 0, state
        while done < full:
            h = self.dt / (1 << level)
            if k1 is None:
                k1 = rates(s)  # kept for the retries from s: rates(s) does not depend on h
            cand = rk4_step(rates, s, h, k1=k1)
            if self._acceptable(s, cand, sub):
                s = cand
                k1 = None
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
        start = end = None
        if field.has_obstacles:
            start = self.obstacle_terms(s)
            end = self.obstacle_terms(cand)
            if not end.outside:
                return False
            moved = math.hypot(cand[0] - s[0], cand[1] - s[1])
            if moved > self.safe_fraction * start.clearance:
                return False
        before = field.value(s[0], s[1], sub, start)
        after = field.value(cand[0], cand[1], sub, end)
        return after <= before + 1e-12 * abs(before)


def simulate(
    system: System,
    start: State,
    dt: float,
    t_final: float,
    mode: str = "safe",
    safe_fraction: float = 0.5,
    stop_at_target: bool = True,
    stall: StallSettings | None = None,
    escape: EscapeSettings | None = None,
    limits: AccelerationLimits | None = None,
) -> Run:
    """Integrate from `start` until t_final, the target (if `stop_at_target`), or a failure.

    With `stall` settings, a local minimum ends the run as "stalled", unless the rule
    answers it (`StallResponse`: with `escape` enabled a virtual landmark is put in force,
    see `lbcs_ros.core.stall`; the path rule of planned landmarks replans). A rule with
    `stall_without_progress` counts as a stall any `dwell` without progress (mean speed
    below `stall.speed`), whatever the gradient. A stateful rule (`reset`) starts from its
    first state. `limits` (sampled mode only, else `ScenarioError`) rate-limit the commands.
    """
    reset = getattr(system.rule, "reset", None)
    if reset is not None:
        reset()
    rule: StallResponse | None = (system.rule if isinstance(system.rule, StallResponse)
                                  else None)
    if escape is not None and escape.enabled:
        rule = EscapeRule(system.rule, system.field, system.target, escape)
        system = dataclasses.replace(system, rule=rule)
    integrator = Integrator(system, mode, dt, safe_fraction, limits)
    builder = RunBuilder(system, mode, dt)
    if stall is not None and getattr(system.rule, "stall_without_progress", False):
        stall = dataclasses.replace(stall, gradient=math.inf)  # no progress is a stall
    detector = StallDetector(stall) if stall is not None else None
    steps = round(t_final / dt)
    state = (float(start[0]), float(start[1]), float(start[2]))
    for k in range(steps + 1):
        t = k * dt
        sub, control = integrator.control(state)
        builder.add(t, state, sub, control, integrator.obstacle_terms(state))
        in_target = system.in_target(state)
        if k == steps or (stop_at_target and in_target):
            return builder.finish("reached" if in_target else "timeout", rule)
        if detector is not None and detector.update(
                t, in_target, state[0], state[1], *system.field.gradient(state[0], state[1], sub)):
            if rule is None or not rule.on_stall(state[0], state[1]):
                builder.stall = Stall(t, state[0], state[1], sub.p, sub.landmark)
                return builder.finish("stalled", rule)
            detector.reset()
            sub, control = integrator.control(state)  # the new landmark, from now on
        result = integrator.step(state, sub, control)
        if result.underflow:
            return builder.finish("step_underflow", rule)
        if result.collided_with >= 0:
            new = result.state
            builder.collision(t + dt, new, result.collided_with)
            return builder.finish("collision", rule)
        state = result.state
    raise AssertionError("unreachable")
