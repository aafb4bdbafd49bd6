# SPDX-License-Identifier: Apache-2.0
"""Goals at run time: the detector plans them, every other node follows (no ROS in here).

The landmark detector plans; every other node follows its plans. The protocol:

- A goal (`goal_pose`, geometry_msgs/PoseStamped, RViz's "2D Goal Pose") must be in the odom
  frame, have an empty frame, or be in the map frame (`lbcs_ros.runtime.map_frame`: kept in
  map, planned in odom with the latest map -> odom, planned again when that moved it more
  than a tolerance; held, said in one line, while map -> odom is not known). The detector
  plans it at once from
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
  its id; the poses are the path, from the pose it was planned from to the goal; the last
  pose's z is the target radius it was planned with when not the scenario's, else 0: a
  goal kept in map is planned with the radius less `map_tolerance`, `kept_radius`). For every
  odom k it publishes the action landmark k and `lbcs/plan_stamp` k
  (sensor_msgs/TimeReference: header.stamp k, time_ref the id of the plan it selected with).
- Every plan the detector publishes has its obstacles on `lbcs/obstacles`, stamped with the
  plan's id: the disks (odom) it was planned among beyond the scenario's own (the map's,
  the scan's; none is an empty list), reliable and transient local like the plan.
- A follower rebuilds a plan from its Path and its obstacles: `plan_scenario(its scenario
  with that target radius and those disks (`follow_plan`), first pose, last pose)` is
  deterministic, so the
  landmarks are the detector's to the bit (and the alphas its own gains' ones), and the
  potentials (24) and the guard take exactly the disks it was planned among.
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
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np

from lbcs_ros.core import ScenarioError
from lbcs_ros.core.frames import quaternion_to_yaw
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.core.vehicles import State
from lbcs_ros.perception.transforms import Pose2D, TransformBuffer
from lbcs_ros.planning.landmarks import plan_scenario
from lbcs_ros.runtime.map_frame import NO_DISKS, FramedGoal, MapView
from lbcs_ros.runtime.stamps import stamp_ns
from lbcs_ros.scenario import Scenario

__all__ = ["FramedGoal", "GoalPlanner", "Plan", "PlanInputs", "Verdict", "aimed",
           "follow_plan", "kept_radius", "obstacles_inputs", "plan_inputs", "with_obstacles"]

PLAN_HISTORY = 10  # plans a late or slow follower can still get from lbcs/plan
# A goal kept in map is planned with at least this share of the target radius (kept_radius).
MIN_TARGET_SHARE = 0.5


@dataclass(frozen=True)
class Plan:
    """A plan in force from odom stamp `ident` (ns; 0 = the scenario's own plan).

    `start` is the pose it was planned from and `goal` its target (with `target_radius`
    when it is not the scenario's, 0 else): the inputs of `plan_scenario`, which is all a
    follower needs to rebuild it. `map_disks` are the map's
    covering disks in odom among `obstacles` (the detector's scan layer knows them).
    """

    ident: int
    scenario: Scenario
    start: State
    goal: tuple[float, float]
    obstacles: FloatArray = field(default_factory=lambda: NO_DISKS)  # beyond the scenario's
    map_disks: FloatArray = field(default_factory=lambda: NO_DISKS)
    target_radius: float = 0.0  # planned with, when not the scenario's (a goal in map)


def with_obstacles(scenario: Scenario, disks: FloatArray) -> Scenario:
    """`scenario` without its `map:` section's disks, with `disks` (k, 3) [x, y, r] in odom
    (22) after its listed obstacles: a plan's map disks are its own (the file's, or those
    of the `map` topic), and so are the scan's. They take `Gains.beta_found` in (25), as
    the disks the offline loop's scans find (`runtime.sensing`); a scenario without
    obstacles or a lidar has none, and raises ScenarioError. The moving obstacles' beta_k
    stay last, after these, as their rows of the field do."""
    d = np.asarray(disks, dtype=float).reshape(-1, 3)
    if not len(d) and scenario.world_map is None:
        return scenario
    if not scenario.gains.beta_found > 0.0:
        raise ScenarioError("gains.beta", "the scenario has no obstacles, so no beta for the "
                            "map's or the scan's disks (give it an obstacle, a map or a lidar)")
    listed = scenario.listed_obstacles.reshape(-1, 3)
    beta = (scenario.gains.beta[:len(listed)] + (min(scenario.gains.beta),) * len(d)
            + scenario.gains.beta[len(scenario.obstacles):])
    return replace(scenario, obstacles=np.vstack((listed, d)),
                   gains=replace(scenario.gains, beta=beta), world_map=None)


class PlanInputs(NamedTuple):
    """What a follower rebuilds a plan from: the pose it was planned from, its goal, the
    disks (odom) beyond the scenario's it was planned among (lbcs/obstacles), and the target
    radius it was planned with when not the scenario's (0: the scenario's)."""

    start: State
    goal: tuple[float, float]
    obstacles: FloatArray = NO_DISKS
    target_radius: float = 0.0

    def key(self) -> tuple[object, ...]:
        """Equal for the same inputs (the disks by their bytes)."""
        d = np.ascontiguousarray(self.obstacles, dtype=float)
        return (tuple(self.start), tuple(self.goal), d.shape, d.tobytes(),
                float(self.target_radius))


def aimed(scenario: Scenario, target_radius: float) -> Scenario:
    """`scenario` with a plan's target radius (0: its own)."""
    if target_radius > 0.0:
        return replace(scenario, target_radius=float(target_radius))
    return scenario


def kept_radius(radius: float, tolerance: float) -> tuple[float, str]:
    """The target radius to plan a goal kept in map with, and a line when it is floored.

    Its plan is made again only once map -> odom moved the goal more than `tolerance` in
    odom, so the goal is up to `tolerance` from where the plan has it: arriving within
    radius - tolerance of that is arriving within `radius` of the goal in map. The radius
    is never below MIN_TARGET_SHARE of the scenario's (a target the controller still
    reaches); then the bound is that plus `tolerance`, said in the line."""
    floor = MIN_TARGET_SHARE * radius
    if radius - tolerance >= floor:
        return radius - tolerance, ""
    return floor, (f"target radius {radius:g} m too small for map_tolerance {tolerance:g} m:"
                   f" planned with {floor:g} m, so within {floor + tolerance:g} m of the goal "
                   "in map")


def follow_plan(scenario: Scenario, inputs: PlanInputs) -> Scenario:
    """The detector's plan of `inputs`, rebuilt among the scenario's listed obstacles and
    the plan's own, with its target radius: deterministic, so the same to the bit."""
    return plan_scenario(with_obstacles(aimed(scenario, inputs.target_radius),
                                        inputs.obstacles), inputs.start, inputs.goal)


class Verdict(NamedTuple):
    """What became of a goal: `accepted`, and one line for the log."""

    accepted: bool
    text: str


class GoalPlanner:
    """The detector's side: goals in, plans out, each applied from the next odom stamp."""

    def __init__(self, base: Scenario, frame: str, map_frame: str = "map",
                 buffer: TransformBuffer | None = None, tolerance: float = 0.05) -> None:
        self.base = base
        self.frame = frame
        self.map_frame = map_frame
        self.view = MapView(buffer or TransformBuffer(), frame, map_frame)
        self._file_map(base)
        self.tolerance = tolerance  # m the goal or the map may move in odom before a replan
        self.sensed: FloatArray = NO_DISKS  # disks in odom the scan found
        self.current = Plan(0, base, base.start, base.target)
        self._held_since: float | None = None  # monotonic s a goal in map waits since
        self._again: str | None = None  # why the goal in force is to be planned again
        self.pending: Plan | None = None
        self._planned_at = -1  # odom stamp the pending plan was planned from
        self._pending_since: float | None = None  # monotonic s it was accepted at
        self._pose: tuple[int, State] | None = None  # latest odom stamp and pose
        self._last_goal: tuple[object, ...] | None = None
        self._replan: tuple[float, float] | None = None  # a goal to plan after a restart
        self.distrust: str | None = None  # why odometry is not trusted now

    def _file_map(self, base: Scenario) -> None:
        """The scenario's own map disks, as the nodes take them: in odom (until a map comes
        on the `map` topic)."""
        if base.world_map is not None and self.view.disks_frame in ("", self.frame):
            disks = base.world_map.disks()
            xmin, xmax, ymin, ymax = base.world_map.grid().extent()
            self.set_map(disks, self.frame, [[xmin, ymin], [xmax, ymin], [xmin, ymax],
                                             [xmax, ymax]])

    def set_base(self, base: Scenario) -> None:
        """The scenario after a parameter change; plans of goals stay in force."""
        self.base = base
        self._file_map(base)
        if self.current.ident == 0:
            self.current = replace(self.current, scenario=base)

    @property
    def goal_in_force(self) -> tuple[float, float]:
        """The goal the robot keeps: the pending one, else the plan in force."""
        if self._replan is not None:
            return self._replan
        return (self.pending or self.current).goal

    @property
    def held(self) -> bool:
        """A goal in map waits for map -> odom."""
        return self._held_since is not None

    def goal(self, stamp: int, frame: str, x: float, y: float) -> Verdict:
        """Check and plan a goal. The same goal message again is taken again (said so)."""
        key = (stamp, frame, float(x).hex(), float(y).hex())  # NaN too is the same again
        again = " (the same goal again)" if key == self._last_goal else ""
        self._last_goal = key
        where = f"goal_pose ({x:g}, {y:g}){again}"
        keep = "; keeping the goal ({:g}, {:g})".format(*self.goal_in_force)
        frame = frame.lstrip("/")
        if frame not in ("", self.frame, self.map_frame):
            return Verdict(False, f"{where}: refused: frame '{frame}' is neither the odom frame "
                                  f"'{self.frame}' nor the map frame '{self.map_frame}'{keep}")
        if not (math.isfinite(x) and math.isfinite(y)):
            return Verdict(False, f"{where}: refused: not finite{keep}")
        if self.distrust is not None:
            return Verdict(False, f"{where}: refused: {self.distrust}{keep}")
        if self._pose is None:
            return Verdict(False, f"{where}: refused: no odometry yet to plan from{keep}")
        previous = self.view.goal
        self.view.goal = FramedGoal(frame, float(x), float(y))
        transform = self.view.now()
        if transform is None:
            self.pending, self._replan = None, None
            self._held_since = time.monotonic()
            return Verdict(True, f"{self._where()}{again}: held until {self.map_frame} -> "
                                 f"{self.frame} is known (none on /tf yet){keep} until then")
        at, pose = self._pose
        verdict = self._plan(at, pose, self._where() + again, transform)
        if verdict.accepted:
            self._replan = None
            self._held_since = None
            return verdict
        self.view.goal = previous
        return Verdict(False, verdict.text + keep)

    def _plan(self, at: int, pose: State, where: str, transform: Pose2D) -> Verdict:
        """Plan the view's goal (the scenario's target when there is none) from `pose`,
        among the scenario's, the map's and the scan's disks, with odom -> map
        `transform`."""
        began = time.perf_counter()
        view = self.view
        goal = view.goal_in_odom(transform)
        x, y = self.base.target if goal is None else goal
        map_disks = view.disks_in_odom(transform)
        extra = np.vstack((map_disks, self.sensed))
        radius, floored = 0.0, ""
        if view.goal is not None and view.goal.frame == self.map_frame:
            radius, floored = kept_radius(self.base.target_radius, self.tolerance)
        try:
            planned = follow_plan(self.base, PlanInputs(pose, (x, y), extra, radius))
        except ScenarioError as exc:
            return Verdict(False, f"{where}: refused: {exc}")
        took = time.perf_counter() - began
        view.used = transform
        self.pending = Plan(0, planned, pose, (x, y), extra, map_disks, radius)
        self._planned_at = at
        self._pending_since = time.monotonic()
        path = planned.plan
        length = f", path {path.length:.2f} m" if path is not None else ""
        to = f" to ({x:.3f}, {y:.3f}) in {self.frame}" if (x, y) != self._given() else ""
        return Verdict(True, f"{where}: planned{to} from ({pose[0]:.3f}, {pose[1]:.3f}) in "
                             f"{took * 1e3:.1f} ms: {len(planned.landmarks)} landmarks{length}; "
                             f"in force from the next odom{'; ' if floored else ''}{floored}")

    def plan_check(self) -> list[str]:
        """What the plan check found wrong with the accepted goal's plan (it still runs)."""
        plan = self.pending
        if plan is None or plan.scenario.landmark_plan is None:
            return []  # held for map -> odom: nothing planned yet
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
        if self._held_since is not None and now - self._held_since > bound:
            self._held_since = now + math.inf  # said once; planned when map -> odom comes
            return (f"{self._where()}: not planned after {bound:g} s: no {self.map_frame} -> "
                    f"{self.frame} on /tf (is localization running?); held until it comes")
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
        """Trusted odometry at `stamp`, before `odom`: a goal that waited (from before a
        restart, or in map for map -> odom) is planned from this pose now, and the goal in
        force is planned again when map -> odom moved it or the map's disks more than
        `tolerance` in odom, or when `again` asked for it (None: nothing planned)."""
        transform = self.view.now()
        if transform is None:
            return None
        if self._replan is not None:
            self._replan = None
            why = "again after the restart"
        elif self._held_since is not None:
            self._held_since = None
            why = f"now that {self.map_frame} -> {self.frame} is known,"
        elif self._again is not None:
            why, self._again = f"again ({self._again})", None
        else:
            moved = self.view.moved(transform)
            if moved <= self.tolerance:
                return None
            why = f"again ({self.map_frame} -> {self.frame} moved it {moved:.3f} m)"
        verdict = self._plan(stamp, pose, self._where(), transform)
        if not verdict.accepted:
            self.view.used = transform  # tried: again only once it moves on
            keep = "; keeping the plan in force to ({:g}, {:g})".format(*self.current.goal)
            return verdict._replace(text=f"{verdict.text} (planning {why}){keep}")
        return verdict._replace(text=verdict.text.replace(": planned", f": planned {why}", 1))

    def again(self, reason: str) -> Verdict | None:
        """Plan the goal in force again from the latest pose now (`reason`: a new map, a
        scan that blocks the plan); None when there is no pose yet or map -> odom is not
        known (then it is planned with the next odom that has them)."""
        self._again = reason
        if self._pose is None or self.distrust is not None:
            return None
        return self.replan(*self._pose)

    def set_map(self, disks: FloatArray, frame: str, corners: FloatArray) -> None:
        """A new map's covering disks in `frame` (the map frame or odom), `corners` the box
        around its cells there: they replace the old ones; the goal is planned again."""
        frame = frame.lstrip("/")
        if frame not in ("", self.frame, self.map_frame):
            raise ScenarioError("map", f"frame '{frame}' is neither the odom frame "
                                f"'{self.frame}' nor the map frame '{self.map_frame}'")
        self.view.map_disks = np.asarray(disks, dtype=float).reshape(-1, 3)
        self.view.disks_frame = frame
        self.view.corners = np.asarray(corners, dtype=float).reshape(-1, 2)

    def _given(self) -> tuple[float, float]:
        goal = self.view.goal
        return self.base.target if goal is None else (goal.x, goal.y)

    def _where(self) -> str:
        x, y = self._given()
        frame = self.view.goal.frame if self.view.goal is not None else ""
        name = "goal_pose" if self.view.goal is not None else "the target"
        shown = f" in '{frame}'" if frame == self.map_frame else ""
        return f"{name} ({x:g}, {y:g}){shown}"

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


def plan_inputs(msg: Any) -> tuple[int, State, tuple[float, float], float] | None:
    """(id, start pose, goal, target radius) of an lbcs/plan Path (any decoding of
    nav_msgs/Path: a node's message or a bag's; the last pose's z is the target radius, 0
    for the scenario's); None if it has no poses."""
    if not msg.poses:
        return None
    first, last = msg.poses[0].pose, msg.poses[-1].pose
    q = first.orientation
    start = (first.position.x, first.position.y, quaternion_to_yaw(q.x, q.y, q.z, q.w))
    return (stamp_ns(msg.header.stamp), start,
            (last.position.x, last.position.y), float(last.position.z))


def obstacles_inputs(msg: Any) -> tuple[int, FloatArray]:
    """(plan id, (k, 3) disks) of an lbcs/obstacles PoseArray (a node's message or a bag's:
    pose k's position is disk k, z its radius)."""
    disks = np.array([(p.position.x, p.position.y, p.position.z) for p in msg.poses],
                     dtype=float).reshape(-1, 3)
    return stamp_ns(msg.header.stamp), disks
