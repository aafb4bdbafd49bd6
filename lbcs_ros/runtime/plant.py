# SPDX-License-Identifier: Apache-2.0
"""The simulator's vehicle: the plant (41) or (5) stepped with a held command, and the end of
its run told with the core's statuses (`lbcs_ros.core.record.STATUSES`); with a `SimWorld`
the collision is judged in the true world, and a `SimulatedLaser` scans along the motion
(`lbcs_ros.runtime.sim_world`). No ROS in here."""

from __future__ import annotations

from lbcs_ros.core import System
from lbcs_ros.core.integration import plant_step, segment_hits_obstacle
from lbcs_ros.core.record import VERDICTS
from lbcs_ros.core.vehicles import State
from lbcs_ros.runtime.sim_world import NO_HIT, Hit, MapOdom, SimulatedLaser, SimulatedScan, SimWorld

MAX_TRAJECTORY_POINTS = 2000  # the trajectory the markers draw, thinned beyond this

Twist = tuple[float, float, float]  # (linear x, linear y, angular z) in the body frame


class Plant:
    """The vehicle of `system` from `start`, `dt` per step, until t_final or the target."""

    def __init__(self, system: System, start: State, dt: float, t_final: float,
                 stop_at_target: bool, world: SimWorld | None = None,
                 laser: SimulatedLaser | None = None) -> None:
        self.system = system
        self.world = None if world is None or world.trivial else world
        self.moving_world = world or SimWorld(MapOdom())  # the check with moving obstacles
        self.laser = laser
        self.state = start
        self.dt = dt
        self.k = 0
        self.last_steps = round(t_final / dt)
        self.stop_at_target = stop_at_target
        self.entered = NO_HIT  # what the last step entered
        self.trajectory: list[tuple[float, float]] = [(start[0], start[1])]

    @property
    def t(self) -> float:
        return self.k * self.dt

    def step(self, twist: Twist) -> list[SimulatedScan]:
        """One step of dt with `twist` held (zero-order hold, as `--mode sampled`); the
        scans finished during it."""
        before, t0 = self.state, self.t
        scans = self._scan(twist)
        self.state = plant_step(self.system, self.state, twist, self.dt)
        self.k += 1
        if self.system.moving:
            self.entered = self.moving_world.collision(self.system, t0, before, self.t,
                                                       self.state)
        elif self.world is None:
            self.hit = segment_hits_obstacle(self.system, before, self.state)
        else:
            self.entered = self.world.collision(self.system, t0, before, self.t, self.state)
        self.trajectory.append((self.state[0], self.state[1]))
        if len(self.trajectory) > MAX_TRAJECTORY_POINTS:
            self.trajectory = [*self.trajectory[::2], self.trajectory[-1]]
        return scans

    def stand(self) -> list[SimulatedScan]:
        """One step of dt standing still, after the finish: time goes on, the laser too, and
        so do the moving obstacles (one that reaches the robot strikes it)."""
        t0, scans = self.t, self._scan((0.0, 0.0, 0.0))
        self.k += 1
        if self.system.moving:
            self.entered = self.moving_world.collision(self.system, t0, self.state, self.t,
                                                       self.state)
        return scans

    @property
    def hit(self) -> int:
        """The obstacle the last step entered (its index in `entered.where`), else -1."""
        return self.entered.index

    @hit.setter
    def hit(self, index: int) -> None:
        self.entered = Hit(index)

    def _scan(self, twist: Twist) -> list[SimulatedScan]:
        if self.laser is None:
            return []
        return self.laser.advance(self.system, self.t, self.state, twist, self.dt)

    def go_on(self, t_final: float) -> None:
        """A new goal after the finish: the run goes on for `t_final` from now."""
        self.last_steps = self.k + round(t_final / self.dt)

    def status(self) -> str | None:
        """How the run ended at this step (collision, reached, timeout), or None if it goes
        on. At t_final inside the target counts as reached."""
        in_target = self.system.in_target(self.state)
        if self.hit >= 0:
            return "collision"
        if in_target and self.stop_at_target:
            return "reached"
        if self.k >= self.last_steps:
            return "reached" if in_target else "timeout"
        return None

    @property
    def hit_name(self) -> str:
        return self.entered.name

    def verdict(self, status: str) -> str:
        """The status as the simulator's log says it; a collision names the obstacle."""
        text = VERDICTS[status]
        return f"{text} with {self.hit_name}" if status == "collision" else text

    def collision(self) -> str:
        """The simulator's error line when the last step entered an obstacle."""
        return f"t = {self.t:g} s: the step entered {self.hit_name}"

    def summary(self, status: str) -> str:
        """The simulator's line at the finish: when, how, the pose and its distance."""
        x, y, theta = self.state
        return (f"finished at t = {self.t:g} s: {self.verdict(status)}; pose "
                f"({x:.4f}, {y:.4f}, {theta:.4f}), "
                f"distance {self.system.distance_to_target(self.state):.4f}")
