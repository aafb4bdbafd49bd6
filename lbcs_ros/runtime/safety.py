# SPDX-License-Identifier: Apache-2.0
"""What keeps stale or non-finite commands off cmd_vel: ROS-free, so tests drive it directly.

- `Watchdog`: silence on an input for longer than a timeout, on the node's clock (which can be
  simulated time, and stops with a dead /clock) and on the wall clock, reported once.
- `pose_from_odometry`: the paper's (x, y, theta) from Odometry fields, or None when they are
  not a pose (NaN, inf, a quaternion of zero or non-finite norm).
- `CommandLaw`: the controller's command for a pose, zero when it cannot be computed finitely,
  within `v_max` always; `finite_twist` is the last check where a message is built.
- `CommandRamp`: the controller's last command and its time, so the next one keeps to the
  scenario's acceleration limits (`limits`); zero commands (watchdog, target) go out unlimited.
- `CommandGuard`: the held-command guard after the limits (`lbcs_ros.core.guard`, the same
  function as `--mode sampled`): the command scaled so that its motion over the hold stays
  outside every obstacle.
- `CommandHold`: the simulator's real-time command: held until older than the command
  timeout, and the clock paced so that a step waits (a bounded time) for the answer to the
  odometry before it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from lbcs_ros.core.controllers import AccelerationLimits
from lbcs_ros.core.frames import command_to_body, control_point, quaternion_to_yaw
from lbcs_ros.core.guard import GuardSettings, guard_scale, moving_guard_scale
from lbcs_ros.core.potentials import Subsystem
from lbcs_ros.core.system import System
from lbcs_ros.core.vehicles import Control, State

Twist3 = tuple[float, float, float]  # (linear.x, linear.y, angular.z)
ZERO_TWIST: Twist3 = (0.0, 0.0, 0.0)


def finite_twist(values: Sequence[float]) -> bool:
    return all(math.isfinite(v) for v in values)


class Watchdog:
    """An input that must arrive at least every `timeout` seconds of the node's clock.

    `heard(now, wall)` on each message; `expired(now, wall)` returns the age that went over
    the timeout, once per silent episode (None otherwise). `now` is the node's clock, which
    can be simulated time; `wall` is a monotonic wall clock. The node's clock governs while
    it runs (a slow simulation is not a silent one); when it stands still (a dead /clock)
    for `timeout` wall seconds, wall time takes over, so the silence is still noticed.
    """

    def __init__(self, timeout: float) -> None:
        self.timeout = timeout
        self.last: tuple[float, float] | None = None
        self.clock: tuple[float, float] | None = None  # (now, wall) when `now` last moved
        self.stale = False

    def _tick(self, now: float, wall: float) -> None:
        if self.clock is None or now != self.clock[0]:
            self.clock = (now, wall)

    def heard(self, now: float, wall: float) -> bool:
        """Note a message; True if the input was stale until now (it came back)."""
        self._tick(now, wall)
        self.last = (now, wall)
        came_back, self.stale = self.stale, False
        return came_back

    def arm(self, now: float, wall: float) -> None:
        """Start timing from now without counting it as a message (and without un-staling)."""
        self._tick(now, wall)
        self.last = (now, wall)

    def age(self, now: float, wall: float) -> float:
        """Age of the last message: on the node's clock, or on the wall if that clock stopped."""
        self._tick(now, wall)
        if self.last is None or self.clock is None:
            return math.inf
        age = now - self.last[0]
        if wall - self.clock[1] > self.timeout:  # the node's clock stands still
            age = max(age, wall - self.last[1])
        return age

    def expired(self, now: float, wall: float) -> float | None:
        if self.last is None or self.stale:
            self._tick(now, wall)
            return None
        age = self.age(now, wall)
        if age > self.timeout:
            self.stale = True
            return age
        return None


def pose_from_odometry(x: float, y: float, qx: float, qy: float, qz: float, qw: float,
                       offset: float = 0.0) -> State | None:
    """The paper's (x, y, theta) from an odometry pose, or None if it is not one.

    A quaternion off unit norm (some drivers publish them) is normalised; one of zero,
    subnormal or non-finite norm is no orientation. `offset` moves a pose reported at the
    rear axle forward to the vehicle's centre.
    """
    if not finite_twist((x, y, qx, qy, qz, qw)):
        return None
    norm2 = qx * qx + qy * qy + qz * qz + qw * qw
    if not 1e-150 < norm2 < 1e150:
        return None
    if abs(norm2 - 1.0) > 1e-9:  # unit quaternions (every simulator odom) stay bit for bit
        n = math.sqrt(norm2)
        qx, qy, qz, qw = qx / n, qy / n, qz / n, qw / n
    yaw = quaternion_to_yaw(qx, qy, qz, qw)
    if offset:
        x, y = control_point(x, y, yaw, offset)
        if not finite_twist((x, y)):
            return None
    return x, y, yaw


class CommandLaw:
    """The controller's command: the law of the action landmark's subsystem, made safe.

    `v_max` of 0 means no limit (the point mass only: for the car it is the v_max of (46)).
    """

    def __init__(self, system: System) -> None:
        self.system = system

    def command(self, pose: State, sub: Subsystem) -> tuple[Control, float] | None:
        """(control, L_p) at `pose`, or None when either is not finite (huge odometry)."""
        system = self.system
        try:
            control = system.controller_output(pose, sub)
            value = system.field.value(pose[0], pose[1], sub)
        except (ArithmeticError, ValueError):
            return None
        if not (finite_twist(control) and math.isfinite(value)):
            return None
        return control, value

    def body_twist(self, control: Control, yaw: float) -> Twist3:
        """The control as a body-frame twist; zero unless finite and within v_max."""
        twist = command_to_body(control, yaw, self.system.model)
        if not finite_twist(twist):
            return ZERO_TWIST
        v_max = self.system.v_max
        if self.system.model == "car":
            speed = abs(twist[0])
        else:
            speed = math.hypot(twist[0], twist[1])
        if math.isfinite(v_max) and speed > v_max:  # rounding of the limit, at most ulps
            scale = v_max / speed
            twist = (twist[0] * scale, twist[1] * scale, twist[2] * scale)
        return twist


class CommandRamp:
    """The last command the controller sent and when, for the acceleration limits.

    `limited` rate-limits a command from the previous one (`AccelerationLimits.apply`, the
    same function as the core's sampled loop) over the time since it; the first one is
    limited from rest over `period` (the scenario's dt, as the core's first step). `stopped`
    notes a zero command, which is never limited (safety first): the next one starts from
    rest over `period` again, however long the robot stood (a watchdog's silence).
    """

    def __init__(self) -> None:
        self.previous: Control = (0.0, 0.0)
        self.time: float | None = None

    def limited(self, control: Control, now: float, limits: AccelerationLimits, model: str,
                period: float, guard: Callable[[Control], Control] | None = None) -> Control:
        """`control` within the limits, then through `guard`; the next one starts from it."""
        if limits.enabled:
            dt = period if self.time is None else max(now - self.time, 0.0)
            control = limits.apply(self.previous, control, dt, model)
        if guard is not None:
            control = guard(control)
        self.previous, self.time = control, now
        return control

    def stopped(self) -> None:
        self.previous, self.time = (0.0, 0.0), None


class CommandGuard:
    """The controller's held-command guard: `guard_scale` over the hold `settings.hold(dt)`;
    with moving obstacles, `moving_guard_scale` at their positions over [t, t + hold].

    `scaled(system, pose, control, t)` is the command scaled by the guard's factor s, which
    stays in `scale` (1 untouched, 0 stopped) for the node to publish; `t` (s) is the time
    the command starts at, the pose's odom stamp.
    """

    def __init__(self, settings: GuardSettings, dt: float) -> None:
        self.settings = settings
        self.hold = settings.hold(dt)
        self.scale = 1.0

    def scaled(self, system: System, pose: State, control: Control, t: float = 0.0) -> Control:
        v, w = float(control[0]), float(control[1])
        self.scale = 1.0
        if self.settings.enabled and (v != 0.0 or w != 0.0):
            car, x, y, yaw = system.model == "car", float(pose[0]), float(pose[1]), float(pose[2])
            obstacles, eta, margin = (system.field.data.obstacles, system.law.eta,
                                      self.settings.margin)
            if system.moving:
                self.scale = moving_guard_scale(obstacles, system.motion, float(t), car, eta, x,
                                                y, yaw, v, w, self.hold, margin)
            else:
                self.scale = guard_scale(obstacles, car, eta, x, y, yaw, v, w, self.hold, margin)
        return v * self.scale, w * self.scale


class CommandHold:
    """The real-time simulator's command: the latest cmd_vel, held until it is too old.

    `timeout` (wall s, 0 = never): once the newest command is older, each step applies zero
    and `current` reports it once. `wait` (wall s, 0 = free-running clock): after odom k is
    published, step k waits up to this long for a command that came after it; so the
    commands never lag the steps by more than one while the pipeline keeps up, however high
    `time_scale` is.
    """

    def __init__(self, timeout: float, wait: float) -> None:
        self.timeout = timeout
        self.wait = wait
        self.twist: Twist3 = ZERO_TWIST
        self.received: float | None = None
        self.asked_at: float | None = None
        self.answered = True
        self.holding = False

    def command(self, twist: Twist3, wall: float, for_this_step: bool = True) -> None:
        """A finite cmd_vel arrived; not `for_this_step` (stamped for an earlier one), it is
        the newest command but does not answer this step's odometry nor count as fresh."""
        self.twist = twist
        if for_this_step:
            self.received = wall
            self.answered = True

    def asked(self, wall: float) -> None:
        """Odometry of a new step went out: its answer is awaited."""
        self.asked_at = wall
        self.answered = False

    def ready(self, wall: float, commanded: bool = True) -> bool:
        """Whether the next step may be taken now; `commanded`: a cmd_vel publisher is there
        (a lone simulator runs at once)."""
        if self.answered or not commanded or self.wait <= 0.0 or self.asked_at is None:
            return True
        return wall - self.asked_at >= self.wait

    def current(self, wall: float) -> tuple[Twist3, str | None]:
        """The command for the step taken now, and "timeout" or "resumed" when that changes."""
        fresh = (self.received is not None and
                 (self.timeout <= 0.0 or wall - self.received <= self.timeout))
        event = None
        if not fresh and not self.holding and self.received is not None:
            event = "timeout"
        elif fresh and self.holding:
            event = "resumed"
        self.holding = not fresh and self.received is not None
        return (self.twist if fresh else ZERO_TWIST), event
