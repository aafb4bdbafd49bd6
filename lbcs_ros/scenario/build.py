# SPDX-License-Identifier: Apache-2.0
"""A scenario's closed loop (the system factory) and its run."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from lbcs_ros.core.controllers import FEASIBLE_LAW, POINT_MASS_LAW, STEERING_LAW, LawData
from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.integration import Sensed, simulate
from lbcs_ros.core.motion import motion_data
from lbcs_ros.core.record import Run
from lbcs_ros.core.switching import DetectionRule, HierarchicalRule, SwitchingRule
from lbcs_ros.core.system import System
from lbcs_ros.planning.landmarks import LandmarkPlan, PathRule, plan_landmarks, plan_record

if TYPE_CHECKING:  # the scenario's methods call these; typing only, no import cycle
    from lbcs_ros.scenario.model import Scenario


def build_system(scenario: Scenario) -> System:
    """The closed loop of `scenario`: its field (11)/(25), switching rule and law."""
    field = scenario.field()
    rule: SwitchingRule
    if scenario.rule == "hierarchical":
        rule = HierarchicalRule(scenario.start[:2], scenario.landmarks[:, :2], scenario.target,
                                scenario.gains.alpha)
    elif scenario.rule == "planned":
        target = scenario.target

        def replan(x: float, y: float, attempt: int) -> LandmarkPlan | None:
            try:
                plan = plan_landmarks(scenario, (x, y), target, attempt)
            except ScenarioError:  # over MAX_PLANNED_LANDMARKS at spacing / k: no replan
                return None
            return plan if isinstance(plan, LandmarkPlan) else None

        rule = PathRule(scenario.start[:2], scenario.landmarks[:, :2], scenario.target,
                        scenario.gains.alpha, scenario.planning.capture, replan,
                        scenario.planning.replan)
    else:
        assert scenario.detection is not None
        rule = DetectionRule(scenario.landmarks[:, :2], scenario.target, scenario.detection,
                             scenario.gains.lam)
    if scenario.car is None:
        law = LawData(POINT_MASS_LAW, mu=float(scenario.gains.mu),
                      varphi=float(scenario.gains.varphi),
                      speed_limit=float(scenario.v_max) if scenario.v_max > 0.0 else math.inf)
    else:
        car = scenario.car
        law = LawData(FEASIBLE_LAW if car.steering == "feasible" else STEERING_LAW,
                      eta=float(car.eta), v_max=float(car.v_max), chi=float(car.chi),
                      rho=float(car.rho), speed_limit=float(car.v_max))
    return System(field, rule, law, scenario.target, scenario.target_radius,
                  motion_data(len(scenario.obstacles), scenario.moving_obstacles))


def run(scenario: Scenario, mode: str | None = None, dt: float | None = None,
        t_final: float | None = None, system: System | None = None,
        sensed: Sensed | None = None) -> Run:
    """Simulate `scenario` with its integration settings unless overridden; `system` and
    `sensed`: a run that learns its world (`lbcs_ros.runtime.scanned_run`)."""
    integ = scenario.integration
    result = simulate(system if system is not None else build_system(scenario),
                      scenario.start, dt or integ.dt,
                      t_final or integ.t_final, mode or integ.mode, integ.safe_fraction,
                      integ.stop_at_target, scenario.stall, scenario.escape, scenario.limits,
                      scenario.guard, integ.delay_steps, sensed)
    result.world = scenario.world()
    replans = result.notes.get("replans")
    if replans is not None:
        result.world["replans"] = [{"at": r["at"], "first_p": r["first_p"],
                                    **({"cause": r["cause"]} if "cause" in r else {}),
                                    **plan_record(r["plan"])} for r in replans]
    return result

