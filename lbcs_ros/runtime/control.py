# SPDX-License-Identifier: Apache-2.0
"""The controller node's command path, ROS-free: the plan followed, the law, the limits.

`ControlPath` holds what a command depends on besides its inputs: the scenario with the
speed limit in force, the closed loop of the plan followed (`PlanFollower`), the law
(16)/(27) or (43)/(46) (`CommandLaw`), the acceleration limits (`CommandRamp`), the
held-command guard (`CommandGuard`), arrival in the target and the stall watch
(`StallDetector`). `command` gives the body twist for a pose and its action landmark, with
what the node says about it (`Note`); the node publishes and logs, nothing more.

`v_max` (the limit in force; 0 means `max_speed`) bounds every command. The scenario's
`limits.max_accel` / `limits.max_decel` rate-limit the commands as `--mode sampled` does,
over the time between the odom stamps (lockstep) or since the previous command (real
time); zero commands (no input, stale input, no finite law) and the target's are not
limited. Then the held-command guard (the scenario's `guard`) scales each command so that
its motion over the hold stays outside every obstacle. A new plan, or a restart of the
odometry, starts the arrival and stall watch afresh.

Moving obstacles (other robots, the detector's tracks) are `movers` (`runtime.movers`): at
a command's time t the plan's field gains one row per moving disk at o_k(t) (W_k (24), the
pass-on-the-right bias of `movers.pass_on_the_right`) and the guard checks the hold
against them where they move over it (`moving_guard_scale`). With none, the command is the
plan's own, bit for bit.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable
from typing import NamedTuple

from lbcs_ros.core.potentials import Subsystem
from lbcs_ros.core.system import System
from lbcs_ros.core.vehicles import State
from lbcs_ros.runtime.goals import PlanInputs, follow_plan
from lbcs_ros.runtime.movers import MoverRows, Movers, mover_beta
from lbcs_ros.runtime.pairing import PlanFollower
from lbcs_ros.runtime.safety import (
    ZERO_TWIST,
    CommandGuard,
    CommandLaw,
    CommandRamp,
    Twist3,
    Watchdog,
)
from lbcs_ros.runtime.stall_watch import StallDetector
from lbcs_ros.scenario import Scenario


class Note(NamedTuple):
    """A line for the node's log: level "info" or "warning"; a `throttled` warning is said
    at most every few seconds."""

    level: str
    text: str
    throttled: bool = False


class Command(NamedTuple):
    """One command: the body twist, and (None for a zero command) the active L_p and the
    guard's scale; `stalled` is the new stall state when it changed, else None."""

    twist: Twist3
    lyapunov: float | None
    guard_scale: float
    notes: list[Note]
    stalled: bool | None = None


class ControlPath:
    """The command for each (pose, action landmark) pair, in the plan followed."""

    plans: PlanFollower

    def __init__(self, scenario: Scenario, limit: float, movers: Movers | None = None) -> None:
        self.limit = limit
        self.plan_ident = 0  # the plan in force (lbcs_ros.runtime.goals)
        self.arrived = False
        self.stalled = False
        self.ramp = CommandRamp()
        self.movers = movers if movers is not None else Movers()
        self.mover_rows = MoverRows()
        self.rebuild(scenario)
        self.plans = PlanFollower(self.plan_system)

    def rebuild(self, scenario: Scenario, limit: float | None = None) -> None:
        """A new scenario (parameters changed) or speed limit: the plans are built again."""
        if limit is not None:
            self.limit = limit
        self.stall = StallDetector(scenario.stall)
        if scenario.lidar is not None:  # its moving disks reach us as tracks (lbcs/tracks)
            scenario = scenario.without_moving()
        if scenario.car is not None:
            scenario = dataclasses.replace(
                scenario, car=dataclasses.replace(scenario.car, v_max=self.limit))
        self.scenario = scenario
        self.guard = CommandGuard(scenario.guard, scenario.integration.dt)
        if hasattr(self, "plans"):  # not the first build: the plans' systems are rebuilt
            self.plans.rebuild()
            self.system = self.plans.systems[self.plan_ident]
        else:
            self.system = self.plan_system(None)
        self.law = CommandLaw(self.system)

    def plan_system(self, inputs: PlanInputs | None) -> System:
        """The closed loop of the scenario's own plan (None) or of a detector's plan, among
        the disks it was planned among (the potentials (24) and the guard take those)."""
        scenario = self.scenario if inputs is None else follow_plan(self.scenario, inputs)
        system = scenario.build_system()
        system.v_max = self.limit
        return system

    def restart(self) -> None:
        """The odometry restarted: what was keyed by its stamps is of the run before."""
        self.plans.restart()
        self.movers.restart()
        self.ramp.stopped()
        self.stall = StallDetector(self.scenario.stall)
        self.arrived = False

    def follow(self, ident: int, system: System) -> Note | None:
        """Answer with plan `ident` from now on; what to say when the plan changed."""
        if ident == self.plan_ident and system is self.system:
            return None
        said = None
        if ident != self.plan_ident:
            target = system.target
            said = Note("info", f"following the plan of t = {ident * 1e-9:.3f} s to "
                        f"({target[0]:g}, {target[1]:g})")
            self.stall = StallDetector(self.scenario.stall)
            self.arrived = False
        self.plan_ident = ident
        self.system = system
        self.law = CommandLaw(system)
        return said

    def zero(self, notes: list[Note] | None = None) -> Command:
        """A zero command (no input, stale input, no finite law): not rate-limited."""
        self.ramp.stopped()
        self.guard.scale = 1.0
        return Command(ZERO_TWIST, None, self.guard.scale, notes or [])

    def with_movers(self, pose: State, t: float) -> tuple[System, CommandLaw]:
        """The plan's system and law at time t: the scenario's moving obstacles placed at
        o_k(t), and the movers after them as the field's last rows and its motion (one time
        base, the odom clock's); the plan's own when there are no movers."""
        system = self.system
        system.place_moving(t)
        moving = self.movers.disks(t)
        if not len(moving):
            return system, self.law
        gains = self.scenario.gains
        rows, motion = self.mover_rows.place(
            system.field.data.obstacles, moving, self.scenario.robot_radius,
            mover_beta(gains.beta, gains.beta_found), float(pose[0]), float(pose[1]), t,
            system.motion if system.moving else None)
        field = copy.copy(system.field)
        field.data = system.field.data._replace(obstacles=rows)
        moved = dataclasses.replace(system, field=field, motion=motion)
        return moved, CommandLaw(moved)

    def command(self, pose: State, sub: Subsystem, t: float, now: float) -> Command:
        """The command at `pose` (its odom stamped `t` s) for action landmark `sub`, among
        the plan's disks, the scenario's moving obstacles placed at t (as the sampled loop
        places them at each row) and the movers at t; `now` is the time for the acceleration
        limits. In the target the law's own command goes out unlimited and unguarded. The
        guard takes every moving disk over the hold from t."""
        system, law = self.with_movers(pose, t)
        notes = [Note("warning", line) for line in self.movers.take_said()]
        result = law.command(pose, sub)
        if result is None:
            return self.zero([*notes, Note("warning", f"odom: no finite command at "
                                           f"({pose[0]:g}, {pose[1]:g}) (far outside the "
                                           "world?); commanding zero", True)])
        arrived = system.in_target(pose)
        if arrived and not self.arrived:
            notes.append(Note("info", f"target reached at ({pose[0]:.3f}, {pose[1]:.3f}), "
                              f"{system.distance_to_target(pose):.3f} from its centre; "
                              "commanding zero"))
        self.arrived = arrived
        stalled = self.watch_for_stall(t, pose, sub, arrived, notes, system)
        control = result[0]
        if self.arrived:
            self.ramp.stopped()
            self.guard.scale = 1.0
        else:
            control = self.ramp.limited(control, now, self.scenario.limits, system.model,
                                        self.scenario.integration.dt,
                                        lambda c: self.guard.scaled(system, pose, c, t))
        return Command(law.body_twist(control, pose[2]), result[1], self.guard.scale,
                       notes, stalled)

    def watch_for_stall(self, t: float, pose: State, sub: Subsystem, arrived: bool,
                        notes: list[Note], system: System | None = None) -> bool | None:
        """A local minimum: at rest short of the target with L flat (said once); the new
        stall state when it changed."""
        f, g = (system or self.system).field.gradient(pose[0], pose[1], sub)
        stalled = self.stall.update(t, arrived, pose[0], pose[1], f, g)
        if stalled and not self.stalled:
            s = self.scenario.stall
            notes.append(Note(
                "warning", f"stalled at ({pose[0]:.3f}, {pose[1]:.3f}), t = {t:.3f} s, "
                f"subsystem {sub.p}: a local minimum of L (moved < {s.speed:g} m/s and mean "
                f"|grad L| < {s.gradient:g} over {s.dwell:g} s)"))
        elif self.stalled and not stalled:
            notes.append(Note("info", "moving again"))
        if stalled == self.stalled:
            return None
        self.stalled = stalled
        return stalled


class LatestLandmark:
    """Real time: the latest action landmark, acted on while the detector answers.

    Its age is timed from the first odom the detector has not answered yet (`landmark_timeout`
    of `watch`): slow odometry is not a dead detector. `times` gives (node clock, wall clock).
    """

    def __init__(self, watch: Watchdog, times: Callable[[], tuple[float, float]]) -> None:
        self.watch = watch
        self.times = times
        self.sub: Subsystem | None = None
        self.awaiting = False
        self.waiting_said = False

    def heard(self, sub: Subsystem) -> Note | None:
        self.sub = sub
        self.awaiting = False
        if self.watch.heard(*self.times()):
            return Note("info", "action_landmark: receiving again")
        return None

    def usable(self) -> tuple[Subsystem | None, list[Note]]:
        """The action landmark to answer an odom with (None: command zero), and what to say."""
        notes: list[Note] = []
        if self.sub is None:
            if not self.waiting_said:
                notes.append(Note("info", "waiting for action_landmark; commanding zero"))
                self.waiting_said = True
            return None, notes
        if not self.awaiting:
            self.awaiting = True
            self.watch.arm(*self.times())
        age = self.watch.expired(*self.times())
        if age is not None:
            notes.append(Note("warning", f"action_landmark: none for {age:.2f} s "
                              f"(landmark_timeout {self.watch.timeout:g} s); commanding zero"))
        return None if self.watch.stale else self.sub, notes
