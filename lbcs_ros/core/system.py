# SPDX-License-Identifier: Apache-2.0
"""One world's closed loop: field, switching rule, vehicle and control law together.

`closed_loop` and `held_twist_rates` are the right-hand sides RK4 steps (`integration`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lbcs_ros.core.controllers import POINT_MASS_LAW, LawData, control_law, steering_angle
from lbcs_ros.core.frames import twist_command
from lbcs_ros.core.jit import inline
from lbcs_ros.core.motion import NO_MOTION, MotionData, place_obstacles
from lbcs_ros.core.potentials import (
    FieldData,
    FloatArray,
    LyapunovField,
    Subsystem,
    lyapunov_gradient,
)
from lbcs_ros.core.switching import SwitchingRule, landmark_at
from lbcs_ros.core.vehicles import Control, State, car_rates, point_mass_rates


@inline
def vehicle_rates(law: LawData, theta: float, v: float, w: float) -> tuple[float, float, float]:
    """The state derivative of the law's vehicle under (v, w): (5) or (41)."""
    if law.kind == POINT_MASS_LAW:
        return point_mass_rates(v, w)
    return car_rates(theta, v, w, law.eta)


@inline
def command(field: FieldData, law: LawData, alpha: float, xl: float, yl: float, x: float,
            y: float, theta: float) -> tuple[float, float]:
    """The law of the subsystem (alpha, xl, yl) at (x, y, theta): (27) or (43)/(46)."""
    f, g = lyapunov_gradient(field, alpha, xl, yl, x, y)
    return control_law(law, f, g, theta)


@inline
def closed_loop(field: FieldData, law: LawData, alpha: float, xl: float, yl: float, x: float,
                y: float, theta: float) -> tuple[float, float, float]:
    """State derivative under the subsystem's law: (27) in (5), or (43)/(46) in (41)."""
    v, w = command(field, law, alpha, xl, yl, x, y, theta)
    return vehicle_rates(law, theta, v, w)


@inline
def held_twist_rates(law: LawData, twist_x: float, twist_y: float, twist_z: float,
                     theta: float) -> tuple[float, float, float]:
    """State derivative under a body-frame twist held over the step (the simulator node)."""
    v, w = twist_command(twist_x, twist_y, twist_z, theta, law.kind != POINT_MASS_LAW)
    return vehicle_rates(law, theta, v, w)


@inline
def row_steering_angle(law: LawData, v: float, w: float) -> float:
    """The car's steering angle for (v, w); NaN for the point mass (it does not steer)."""
    if law.kind == POINT_MASS_LAW:
        return math.nan
    return steering_angle(v, w, law.eta)


@inline
def target_reached(x: float, y: float, a: float, b: float, radius: float) -> bool:
    """The centre is in the target disk of `radius` about (a, b)."""
    return math.hypot(x - a, y - b) <= radius


@dataclass
class System:
    """Everything needed to evaluate the switched closed loop of one scenario."""

    field: LyapunovField
    rule: SwitchingRule
    law: LawData  # the vehicle and its control law (LawData.kind)
    target: tuple[float, float]
    target_radius: float
    motion: MotionData = NO_MOTION  # the moving obstacles: the field's last rows

    @property
    def model(self) -> str:
        return self.law.model

    @property
    def v_max(self) -> float:
        """The speed limit on the law's commands (inf: none; the controller node sets it)."""
        return self.law.speed_limit

    @v_max.setter
    def v_max(self, value: float) -> None:
        self.law = self.law._replace(speed_limit=float(value))

    @property
    def moving(self) -> bool:
        """The field has moving obstacles (its last rows, `motion`)."""
        return self.motion.count.shape[0] > 0

    @property
    def still_obstacles(self) -> FloatArray:
        """The field's rows of the obstacles that stand still (the moving ones come last)."""
        rows = self.field.data.obstacles
        return rows[:self.motion.first] if self.moving else rows

    def place_moving(self, t: float) -> None:
        """Put the moving obstacles' rows of the field at their centres o_k(t) of W_k (24)
        (in place: the field is this system's own): a node's command at its odom time t."""
        if self.moving:
            place_obstacles(self.field.data.obstacles, self.motion, float(t))

    def select(self, state: State) -> Subsystem:
        """The subsystem the switching rule puts in force at `state`."""
        return self.rule.select(state[0], state[1])

    def command(self, state: State, sub: Subsystem) -> Control:
        """The control law of subsystem `sub` at `state`, with the speed limit enforced."""
        return command(self.field.data, self.law, sub.alpha, sub.xl, sub.yl, float(state[0]),
                       float(state[1]), float(state[2]))

    def subsystem_at_point(self, x: float, y: float) -> Subsystem | None:
        """The subsystem of the detector's `action_landmark` point (NaN: none in force), or
        None when the point is no landmark of this world."""
        if math.isnan(x) and math.isnan(y):
            return self.rule.subsystem_of(-1)
        ident = landmark_at(self.rule, x, y)
        return self.rule.subsystem_of(ident) if ident >= 0 else None

    def controller_output(self, state: State, sub: Subsystem) -> Control:
        """What the controller node commands: the law of `sub`, or zero in the target."""
        if self.in_target(state):
            return 0.0, 0.0
        return self.command(state, sub)

    def closed_loop(self, state: State, sub: Subsystem) -> State:
        """State derivative with the law of `sub` applied continuously."""
        return closed_loop(self.field.data, self.law, sub.alpha, sub.xl, sub.yl,
                           float(state[0]), float(state[1]), float(state[2]))

    def steering_angle(self, control: Control) -> float:
        """The car's steering angle for a command; nan for the point mass (it does not steer)."""
        return row_steering_angle(self.law, float(control[0]), float(control[1]))

    def distance_to_target(self, state: State) -> float:
        return math.hypot(state[0] - self.target[0], state[1] - self.target[1])

    def in_target(self, state: State) -> bool:
        return target_reached(float(state[0]), float(state[1]), float(self.target[0]),
                              float(self.target[1]), float(self.target_radius))
