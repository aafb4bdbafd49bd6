# SPDX-License-Identifier: Apache-2.0
"""Goals at run time: the detector plans them, every other node follows (no ROS in here).

The landmark detector plans; every other node follows its plans. The protocol:

- A goal (`goal_pose`, geometry_msgs/PoseStamped, RViz's "2D Goal Pose") must be in the odom
  frame or have an empty frame: there is no TF lookup. The detector plans it at once from
  the latest odometry pose (`plan_scenario`, the scenario's `planning` settings); a goal in
  another frame, inside an obstacle or unreachable is refused with one logged reason and the
  plan in force stays (`GoalPlanner.goal`). The same goal sent again (even with the same
  stamp: the way out of a local minimum) is planned again from the pose of now, with a line.
  Only trusted odometry counts (`lbcs_ros.runtime.odometry`): while it is not trusted (two
  publishers) a goal is refused, and after a restart (stamps back) the poses before it are
  forgotten and a goal still waiting is planned again from the first pose after it.
- An accepted plan applies from the next odom stamp the detector handles (the first after
  the pose it was planned from), and that stamp, in ns, is its id. A plan that has not come
  into force `GoalPlanner.overdue`'s bound after it was accepted (no newer odometry: a
  stopped robot driver) is said once, in one line; it still comes into force with the next
  odometry. Id 0 is the scenario's
  own plan: its file landmarks, or the landmarks planned at start-up when its planning is
  enabled (every node plans those itself, from the same file, to the same result).
- On adopting a plan the detector publishes it on `lbcs/plan` (nav_msgs/Path stamped with
  its id; the poses are the path, from the pose it was planned from to the goal). For every
  odom k it publishes the action landmark k and `lbcs/plan_stamp` k
  (sensor_msgs/TimeReference: header.stamp k, time_ref the id of the plan it selected with).
- A follower rebuilds a plan from its Path: `plan_scenario(its scenario, first pose, last
  pose)` is deterministic, so the landmarks are the detector's to the bit (and the alphas
  its own gains' ones).
- The controller answers stamp k only with the plan that stamp's action landmark was
  selected with (`lbcs_ros.runtime.pairing.PlanFollower`), whatever order DDS delivers the
  three topics in: no message on one topic is ordered against another. Nothing waits for
  what is not coming: `lbcs/plan` is reliable and transient local and keeps the last
  `PLAN_HISTORY` plans, and a lost plan stamp is sent again with the landmark when the
  simulator sends odom k again.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

from lbcs_ros.core import ScenarioError
from lbcs_ros.core.frames import quaternion_to_yaw
from lbcs_ros.core.vehicles import State
from lbcs_ros.perception.transforms import Pose2D, TransformBuffer
from lbcs_ros.planning.landmarks import plan_scenario
from lbcs_ros.runtime.stamps import stamp_ns
from lbcs_ros.scenario import Scenario

PLAN_HISTORY = 10  # plans a late or slow follower can still get from lbcs/plan


@dataclass(frozen=True)
class Plan:
    """A plan in force from odom stamp `ident` (ns; 0 = the scenario's own plan).

    `start` is the pose it was planned from and `goal` its target: the inputs of
    `plan_scenario`, which is all a follower needs to rebuild it.
    """

    ident: int
    scenario: Scenario
    start: State
    goal: tuple[float, float]


class Verdict(NamedTuple):
    """What became of a goal: `accepted`, and one line for the log."""

    accepted: bool
    text: str


class GoalPlanner:
    """The detector's side: goals in, plans out, each applied from the next odom stamp."""

    def __init__(self, base: Scenario, frame: str) -> None:
        self.base = base
        self.frame = frame
        self.current = Plan(0, base, base.start, base.target)
        self.pending: Plan | None = None
        self._planned_at = -1  # odom stamp the pending plan was planned from
        self._pending_since: float | None = None  # monotonic s it was accepted at
        self._pose: tuple[int, State] | None = None  # latest odom stamp and pose
        self._last_goal: tuple[object, ...] | None = None
        self._replan: tuple[float, float] | None = None  # a goal to plan after a restart
        self.distrust: str | None = None  # why odometry is not trusted now

    def set_base(self, base: Scenario) -> None:
        """The scenario after a parameter change; plans of goals stay in force."""
        self.base = base
        if self.current.ident == 0:
            self.current = replace(self.current, scenario=base)

    @property
    def goal_in_force(self) -> tuple[float, float]:
        """The goal the robot keeps: the pending one, else the plan in force."""
        if self._replan is not None:
            return self._replan
        return (self.pending or self.current).goal

    def goal(self, stamp: int, frame: str, x: float, y: float) -> Verdict:
        """Check and plan a goal. The same goal message again is taken again (said so)."""
        key = (stamp, frame, float(x).hex(), float(y).hex())  # NaN too is the same again
        again = " (the same goal again)" if key == self._last_goal else ""
        self._last_goal = key
        where = f"goal_pose ({x:g}, {y:g}){again}"
        keep = "; keeping the goal ({:g}, {:g})".format(*self.goal_in_force)
        if frame not in ("", self.frame):
            return Verdict(False, f"{where}: refused: frame '{frame}' is not the odom frame "
                                  f"'{self.frame}' (goals are not transformed){keep}")
        if not (math.isfinite(x) and math.isfinite(y)):
            return Verdict(False, f"{where}: refused: not finite{keep}")
        if self.distrust is not None:
            return Verdict(False, f"{where}: refused: {self.distrust}{keep}")
        if self._pose is None:
            return Verdict(False, f"{where}: refused: no odometry yet to plan from{keep}")
        at, pose = self._pose
        verdict = self._plan(at, pose, x, y, where)
        if verdict.accepted:
            self._replan = None
            return verdict
        return Verdict(False, verdict.text + keep)

    def _plan(self, at: int, pose: State, x: float, y: float, where: str) -> Verdict:
        began = time.perf_counter()
        try:
            planned = plan_scenario(self.base, pose, (x, y))
        except ScenarioError as exc:
            return Verdict(False, f"{where}: refused: {exc}")
        took = time.perf_counter() - began
        self.pending = Plan(0, planned, pose, (x, y))
        self._planned_at = at
        self._pending_since = time.monotonic()
        path = planned.plan
        length = f", path {path.length:.2f} m" if path is not None else ""
        return Verdict(True, f"{where}: planned from ({pose[0]:.3f}, {pose[1]:.3f}) in "
                             f"{took * 1e3:.1f} ms: {len(planned.landmarks)} landmarks{length}; "
                             "in force from the next odom")

    def plan_check(self) -> list[str]:
        """What the plan check found wrong with the accepted goal's plan (it still runs)."""
        plan = self.pending
        assert plan is not None and plan.scenario.landmark_plan is not None
        return list(plan.scenario.landmark_plan.violations)

    def untrusted(self, reason: str) -> None:
        """Odometry is not trusted now (`OdomTrust`); `reason` ends a refusal's line."""
        self.distrust = reason

    def restart(self) -> None:
        """The odometry restarted (stamps went back): forget the poses before it; a goal
        not yet in force is planned again from the first pose after it."""
        self._pose = None
        if self.pending is not None:
            self._replan = self.pending.goal
        self.pending = None
        self._pending_since = None
        self._planned_at = -1

    def overdue(self, now: float, bound: float) -> str | None:
        """One line, once, when the pending plan is still not in force `bound` s after it
        was accepted (`now`: monotonic s)."""
        if self.pending is None or self._pending_since is None:
            return None
        if now - self._pending_since <= bound:
            return None
        self._pending_since = None
        goal = self.pending.goal
        return (f"goal_pose ({goal[0]:g}, {goal[1]:g}): not in force after {bound:g} s: no "
                f"odometry newer than t = {self._planned_at * 1e-9:.3f} s, the pose it was "
                "planned from (is the robot's odometry running?); it comes into force with "
                "the next odom")

    def replan(self, stamp: int, pose: State) -> Verdict | None:
        """Trusted odometry at `stamp`, before `odom`: a goal that waited from before a
        restart is planned from this pose now (None: no such goal)."""
        if self._replan is None:
            return None
        x, y = self._replan
        self._replan = None
        verdict = self._plan(stamp, pose, x, y, f"goal_pose ({x:g}, {y:g})")
        return verdict._replace(text=verdict.text.replace(
            ": planned from", ": planned again after the restart from", 1))

    def odom(self, stamp: int, pose: State) -> Plan | None:
        """Trusted odometry at `stamp`; returns the pending plan if it comes into force now."""
        self.distrust = None
        adopted = None
        if self.pending is not None and stamp > self._planned_at:
            adopted = self.current = replace(self.pending, ident=stamp)
            self.pending = None
            self._pending_since = None
        if self._pose is None or stamp >= self._pose[0]:
            self._pose = (stamp, pose)
        return adopted


def plan_inputs(msg: Any) -> tuple[int, State, tuple[float, float]] | None:
    """(id, start pose, goal) of an lbcs/plan Path (any decoding of nav_msgs/Path: a node's
    message or a bag's); None if it has no poses."""
    if not msg.poses:
        return None
    first, last = msg.poses[0].pose, msg.poses[-1].pose
    q = first.orientation
    start = (first.position.x, first.position.y, quaternion_to_yaw(q.x, q.y, q.z, q.w))
    return (stamp_ns(msg.header.stamp), start,
            (last.position.x, last.position.y))


@dataclass(frozen=True)
class FramedGoal:
    """A goal position (x, y) in `frame`."""

    frame: str
    x: float
    y: float

    def in_frame(self, buffer: TransformBuffer, odom_frame: str, stamp_ns: int | None
                 ) -> tuple[float, float]:
        """The goal in `odom_frame` at `stamp_ns` (None: the latest transform): odom ->
        frame applied to the goal; the goal itself when it is given in odom."""
        if self.frame == odom_frame:
            return self.x, self.y
        t: Pose2D = buffer.lookup_2d(odom_frame, self.frame, stamp_ns)
        p = t.apply([[self.x, self.y]])[0]
        return float(p[0]), float(p[1])
