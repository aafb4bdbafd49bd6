# SPDX-License-Identifier: Apache-2.0
"""`lbcs simulate` with a lidar: the closed loop that finds its obstacles by the scan.

The compiled loop (`core.integration.simulate`) runs in chunks of one scan period
(`lidar.rate`); between two chunks `ScanLoop.sense` simulates the scan at the pose
(`sensing.TrueWorld`: obstacles, unknown obstacles, the map's cells), feeds it to
`sensing.Sensing`, and when the plan ahead is blocked replans from the pose among every
disk known now; the next chunk runs with the field (24) of those disks and the new plan.
The potentials, the guard and the planner see only what is known; the motion of every step
is checked against what they do not know, the unknown obstacles: the chord between the
recorded states, in sampled mode the held motion of the applied command, as the compiled
loop judges a collision. The known disks (the listed obstacles with the map's disks) are
the compiled loop's own: its safe step and guard judge them on the motion itself (the
chord between two rows of a fast robot can cut a disk its sub-steps went round).

Moving obstacles (issue 20) are seen only through the scan: `TrueWorld` places them at the
scan's time, `Sensing` tracks them, and each chunk's system takes the confirmed tracks as
constant-velocity obstacles from the scan's time (`Sensing.moving_world`, the motion rows
of (24), the guard and the safe step at their predicted positions over the chunk). The
true moving disks are checked against the robot's chord of every step with both moving
(`core.motion.moving_contact`): the robot's collision or struck, as the compiled loop
names one.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from lbcs_ros.core.guard import motion_contact
from lbcs_ros.core.integration import THETA, V, W, X, Y
from lbcs_ros.core.motion import NO_MOTION, motion_data, moving_contact
from lbcs_ros.core.potentials import REACH, FloatArray
from lbcs_ros.core.record import Run
from lbcs_ros.core.system import System
from lbcs_ros.core.vehicles import State
from lbcs_ros.perception.lidar import TWO_PI
from lbcs_ros.perception.scan import HIT, ScanPoints, unseen_distance
from lbcs_ros.perception.transforms import NS, Pose2D
from lbcs_ros.planning.landmarks import LandmarkPlan, PathRule
from lbcs_ros.runtime.sensing import Sensing, TrueWorld
from lbcs_ros.runtime.sim_world import moving_disks
from lbcs_ros.scenario.build import build_system
from lbcs_ros.scenario.build import run as run_system
from lbcs_ros.scenario.model import Scenario


class ScanLoop:
    """The `core.integration.Sensed` of a scenario with a lidar (module doc)."""

    def __init__(self, scenario: Scenario, dt: float, mode: str) -> None:
        assert scenario.lidar is not None
        self.scenario = scenario
        self.dt = dt
        self.mode = mode
        self.period_steps = max(1, round(scenario.lidar.period / dt))
        # The simulated world is static: what a scan found stays found (a beam that grazes
        # a cell of an obstacle's edge clears it in the layer; the plan would flicker).
        self.sensing = Sensing(scenario, remember=True)
        # every scan is placed at its own odometry pose: a short history is enough
        self.sensing.watch.history_ns = round(2 * scenario.lidar.period * NS)
        self.world = TrueWorld(scenario)
        everything = np.vstack((scenario.obstacles, scenario.unknown_obstacles))
        self.true_disks = everything
        moving = scenario.moving_obstacles
        # the still disks, then the moving ones (their REACH; the centres are `true_motion`'s)
        self.true_field = dataclasses.replace(scenario, obstacles=everything, gains=(
            dataclasses.replace(scenario.gains, beta=(1.0,) * (len(everything) + len(moving))
                                ))).field().data
        # The known disks are the compiled loop's own (its safe step, its guard): checked
        # again on the chord between rows, a fast robot's curve round one would be a hit.
        self.known_q = len(scenario.obstacles)
        self.true_unknown = self.true_field.obstacles[self.known_q:len(everything)]
        self.true_motion = motion_data(len(everything), moving) if moving else NO_MOTION
        self.tracked = 0  # tracks handed to the chunks, summed
        self.known_rows = len(scenario.obstacles)  # the last chunk's still rows (the tracks after)
        self.scan_replans = 0
        self.failed_replans: list[dict[str, Any]] = []
        self.last_points: FloatArray = np.zeros((0, 2))
        self.rule: PathRule | None = None
        self.hit: tuple[int, int, float, float] | None = None  # into the true world
        self.least_found_clearance = math.inf  # the robot's, to the disks known, at a find
        # the fastest a disk the scan has not shown moves (the world's moving disks' bound)
        self.hidden_speed = max((m.top_speed for m in moving), default=0.0)
        self.speed_limit = math.inf  # the law's own, set by `attach`
        self.least_sight_speed = math.inf

    def attach(self, system: System) -> None:
        """The run's system: its path rule's stall replans plan among the disks known now."""
        self.speed_limit = system.v_max
        if isinstance(system.rule, PathRule):
            self.rule = system.rule
            system.rule.replanner = self._stall_replan

    def _stall_replan(self, x: float, y: float, attempt: int) -> LandmarkPlan | None:
        plan = self.sensing.replan(x, y, attempt)
        return plan if isinstance(plan, LandmarkPlan) else None

    def sense(self, k: int, state: State, system: System) -> System:
        x, y, theta = (float(v) for v in state)
        pose = Pose2D(x, y, theta)
        stamp = round(k * self.dt * NS)
        sensing = self.sensing
        before = sensing.found
        sensing.add_odometry(stamp, pose)
        seen = sensing.add_scan(self.world.scan(pose, stamp))
        assert seen is not None  # odometry at the scan's own stamp covers it
        points = seen.result.points
        self.last_points = points.ends[points.kind == HIT]
        if seen.blocked:
            sensing.progress(x, y)  # only then: what the robot has passed no longer counts
            seen = sensing.recheck(seen)
        if seen.blocked and self.rule is not None:
            plan = sensing.replan(x, y)
            if isinstance(plan, LandmarkPlan):
                self.rule.follow(x, y, plan, cause="scan")
                self.scan_replans += 1
            else:  # no way among the disks known now: go on (a stall replans later)
                self._failed(k * self.dt, plan)
        if self.true_motion.count.shape[0]:
            system = self._with_tracks(k, x, y, system)
        elif sensing.found is not before:
            # below 0: a disk found inside the robot's reach (W_k <= 0 at once, (24))
            self.least_found_clearance = min(self.least_found_clearance,
                                             sensing.clearance(x, y))
            system = dataclasses.replace(system, field=sensing.world().field())
        return self._within_sight(seen.result.points, x, y, system)

    def _within_sight(self, points: ScanPoints, x: float, y: float, system: System) -> System:
        """The chunk's speed limit: the robot does not outrun its scan (docs/theory.md,
        "Moving obstacles"). Over the scan period T it moves at most
        D - r_a - v_h T, D the distance to the nearest point the scan did not show free
        (`unseen_distance`, the disks known and the tracks' disks seeing through), v_h the
        fastest a hidden disk moves: a disk there cannot reach the robot within the chunk,
        so W_k > 0 over it for every disk the scan could not see. A scan short of the full
        circle leaves the space behind the robot unseen, D would be 0: not bounded (the
        rule needs a bound that depends on the direction of motion; not done)."""
        lidar = self.scenario.lidar
        assert lidar is not None
        if lidar.field_of_view < TWO_PI - 1e-9:
            return system
        known = self.sensing.disks()
        moving = self.sensing.moving_obstacles(0.0)
        if moving:
            known = np.vstack((known, moving_disks(moving, [self.sensing.tracks_time])[0]))
        period = self.period_steps * self.dt
        sight = unseen_distance(points, x, y, known, lidar.field_of_view / lidar.beams)
        room = sight - self.scenario.robot_radius - self.hidden_speed * period
        limit = min(self.speed_limit, max(room, 0.0) / period)
        self.least_sight_speed = min(self.least_sight_speed, limit)
        return dataclasses.replace(system, law=system.law._replace(speed_limit=limit))

    def _with_tracks(self, k: int, x: float, y: float, system: System) -> System:
        """The chunk's system: the disks known now and the tracks, predicted over the chunk.
        A track's disk that reaches the robot is cut: the robot is outside every true disk
        (`true_hit` checked it), and inside a disk the barrier (24) would pull it in. The
        growth for the estimate's spread goes first (to 0.9 of the robot's distance, not
        below the fitted radius); a fitted radius that reaches the robot itself is cut to
        just short of it (the scan saw the near side there: it is the robot's neighbour)."""
        sensing = self.sensing
        world = sensing.moving_world(self.period_steps * self.dt)
        tracker = sensing.tracker
        fitted = (tracker.confirmed(tentative=True).disks[:, 2] if tracker is not None
                  and world.moving_obstacles else np.zeros(0))
        t = k * self.dt
        r_a = self.scenario.robot_radius
        moving = []
        centres = moving_disks(world.moving_obstacles, [t])[0]
        for m, r_fit, (cx, cy, _) in zip(world.moving_obstacles, fitted, centres, strict=True):
            room = math.hypot(x - cx, y - cy) - r_a
            radius = m.radius
            if radius >= 0.9 * room:
                radius = max(min(radius, 0.9 * room), min(float(r_fit), 0.999 * room), 0.0)
            moving.append(m if radius == m.radius else dataclasses.replace(m, radius=radius))
        world = dataclasses.replace(world, moving_obstacles=tuple(moving))
        self.tracked += len(moving)
        self.known_rows = len(world.obstacles)
        self.least_found_clearance = min(self.least_found_clearance,
                                         sensing.clearance(x, y))
        return dataclasses.replace(system, field=world.field(),
                                   motion=motion_data(len(world.obstacles), world.moving_obstacles))

    def _failed(self, t: float, reason: str) -> None:
        """A replan that found no way: counted per reason, the first time kept."""
        for entry in self.failed_replans:
            if entry["reason"] == reason:
                entry["count"] += 1
                return
        self.failed_replans.append({"reason": reason, "first_t": t, "count": 1})

    def true_hit(self, table: np.ndarray, k0: int, k1: int, state: State
                 ) -> tuple[int, int, float, float] | tuple[int, int, float, float, bool] | None:
        if k1 <= k0:
            return None
        pts = np.vstack((table[k0:k1, [X, Y]], [[state[0], state[1]]]))
        still = self._still_hit(table, k0, k1, pts) if len(self.true_unknown) else None
        if self.true_motion.count.shape[0]:
            moved = self._moving_hit(table, k0, k1 if still is None else still[0] + 1, pts)
            if moved is not None:
                self.hit = moved[:4]
                return moved
        return still

    def _moving_hit(self, table: np.ndarray, k0: int, k1: int, pts: FloatArray
                    ) -> tuple[int, int, float, float, bool] | None:
        """The first step of k0..k1 - 1 whose chord (a car's arc off it by its sagitta)
        meets a true moving disk, both moving over the step; struck as `core.motion.struck`."""
        car = self.scenario.car is not None
        for j in range(k0, k1):
            a, b = pts[j - k0], pts[j + 1 - k0]
            sag = 0.0
            if car:  # the last step's heading at its end is not in the table: its start's
                turn = abs(table[min(j + 1, k1 - 1), THETA] - table[j, THETA])
                sag = 0.125 * math.hypot(b[0] - a[0], b[1] - a[1]) * turn
            hit, _, _, _, cr, co = moving_contact(self.true_field.obstacles, self.true_motion,
                                                  j * self.dt, (j + 1) * self.dt, a[0], a[1],
                                                  b[0], b[1], sag)
            if hit >= 0:
                return (j, self.true_motion.first + hit, float(b[0]), float(b[1]),
                        bool(co > 0.0 and not cr > 0.0))
        return None

    def _still_hit(self, table: np.ndarray, k0: int, k1: int, pts: FloatArray
                   ) -> tuple[int, int, float, float] | None:
        obs = self.true_unknown
        if self.mode == "sampled":
            return self._held_hit(table, k0, k1, pts)
        a, b = pts[:-1], pts[1:]
        e = b - a
        length2 = np.einsum("ij,ij->i", e, e)
        c = obs[None, :, :2] - a[:, None, :]
        u = np.clip(np.einsum("ijk,ik->ij", c, e) / np.where(length2 > 0.0, length2, 1.0)[:, None],
                    0.0, 1.0)
        gap2 = ((c - u[:, :, None] * e[:, None, :]) ** 2).sum(axis=2) - obs[None, :, REACH] ** 2
        steps, disks = np.nonzero(gap2 <= 0.0)
        if not steps.size:
            return None
        j = int(steps[0])
        self.hit = (k0 + j, self.known_q + int(disks[0]), float(b[j, 0]), float(b[j, 1]))
        return self.hit

    def _held_hit(self, table: np.ndarray, k0: int, k1: int, pts: FloatArray
                  ) -> tuple[int, int, float, float] | None:
        """Sampled mode: the held motion of the command applied in each step (row j - d's)."""
        law = self.scenario.car
        car = law is not None
        eta = law.eta if law is not None else 0.0
        d = self.scenario.integration.delay_steps
        for j in range(k0, k1):
            v, w = (table[j - d, V], table[j - d, W]) if j >= d else (0.0, 0.0)
            theta = table[j, THETA]
            gap, nearest = motion_contact(self.true_unknown, car, eta, table[j, X],
                                          table[j, Y], theta, v, w, self.dt)
            if not gap > 0.0 and nearest >= 0:
                n = j + 1 - k0
                self.hit = (j, self.known_q + nearest, float(pts[n, 0]), float(pts[n, 1]))
                return self.hit
        return None

    def record(self) -> dict[str, Any]:
        """What the run learnt, for its world (CSV header, plots)."""
        s = self.sensing
        tracked = {"tracked": self.tracked} if self.true_motion.count.shape[0] else {}
        return {"scans": s.scans, "replans": self.scan_replans, "found": len(s.found), **tracked,
                "found_disks": s.found.tolist(), "failed_replans": self.failed_replans,
                "least_found_clearance": (self.least_found_clearance
                                          if math.isfinite(self.least_found_clearance)
                                          else None),
                "least_sight_speed": (self.least_sight_speed
                                      if math.isfinite(self.least_sight_speed) else None),
                "last_scan": self.last_points.tolist()}


def run_scanned(scenario: Scenario, mode: str | None = None, dt: float | None = None,
                t_final: float | None = None) -> Run:
    """Simulate `scenario` closed-loop with its simulated scan (module doc); without a lidar
    the plain run."""
    if scenario.lidar is None:
        return scenario.run(mode=mode, dt=dt, t_final=t_final)
    step = dt or scenario.integration.dt
    loop = ScanLoop(scenario, step, mode or scenario.integration.mode)
    system = build_system(loop.sensing.scenario)  # the moving ones are not known: tracked
    loop.attach(system)
    run = run_system(scenario, mode, dt, t_final, system=system, sensed=loop)
    run.world["scan"] = loop.record()
    q = len(scenario.obstacles)
    c = run.collision
    if c is not None and c.obstacle >= q:
        # true_hit numbers the true world (obstacles, unknown ones, moving ones); the
        # compiled loop the disks known (obstacles, those found, then the tracks)
        still = len(loop.true_disks)
        if loop.hit is None:
            key = "found_disk"
            if loop.true_motion.count.shape[0] and c.obstacle >= loop.known_rows:
                key = "track"
                # A track's predicted disk, not a true one: true_hit saw the robot's every
                # step up to here clear of the true disks, so this is no collision. A robot
                # stopped there can only be struck later, never the robot's: "blocked".
                run.status = "blocked"
                run.collision = dataclasses.replace(c, kind="blocked")
            run.notes[key] = c.obstacle - q
        elif c.obstacle >= still:
            run.notes["moving_obstacle"] = c.obstacle - still
        else:
            run.notes["unknown_obstacle"] = c.obstacle - q
    return run
