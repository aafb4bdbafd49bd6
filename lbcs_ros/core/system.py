# SPDX-License-Identifier: Apache-2.0
"""One world's closed loop: field, switching rule, vehicle and control law together."""

from __future__ import annotations

import math
from dataclasses import dataclass

from lbcs_ros.core.controllers import (
    FeasibleSteeringController,
    PointMassController,
    SteeringController,
    limit_speed,
    steering_angle,
)
from lbcs_ros.core.potentials import LyapunovField, Subsystem
from lbcs_ros.core.switching import SwitchingRule, landmark_at
from lbcs_ros.core.vehicles import CarLike, Control, PointMass, State


@dataclass
class System:
    """Everything needed to evaluate the switched closed loop of one scenario."""

    field: LyapunovField
    rule: SwitchingRule
    vehicle: PointMass | CarLike
    controller: PointMassController | SteeringController | FeasibleSteeringController
    target: tuple[float, float]
    target_radius: float
    v_max: float = math.inf

    @property
    def model(self) -> str:
        return self.vehicle.model

    def select(self, state: State) -> Subsystem:
        """The subsystem the switching rule puts in force at `state`."""
        return self.rule.select(state[0], state[1])

    def command(self, state: State, sub: Subsystem) -> Control:
        """The control law of subsystem `sub` at `state`, with the speed limit enforced."""
        f, g = self.field.gradient(state[0], state[1], sub)
        return limit_speed(self.controller.command(f, g, state[2]), self.model, self.v_max)

    def subsystem_at_point(self, x: float, y: float) -> Subsystem | None:
        """The subsystem of an action landmark given as a point (NaN: none in force).

        None when the point is no landmark of this world. This is how the controller
        node reads the detector's `action_landmark`.
        """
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
        return self.vehicle.rates(state, self.command(state, sub))

    def steering_angle(self, control: Control) -> float:
        """The car's steering angle for a command; nan for the point mass (it does not steer)."""
        if isinstance(self.vehicle, CarLike):
            return steering_angle(control[0], control[1], self.vehicle.eta)
        return math.nan

    def distance_to_target(self, state: State) -> float:
        return math.hypot(state[0] - self.target[0], state[1] - self.target[1])

    def in_target(self, state: State) -> bool:
        return self.distance_to_target(state) <= self.target_radius
