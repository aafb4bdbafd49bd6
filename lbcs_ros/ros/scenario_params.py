# SPDX-License-Identifier: Apache-2.0
"""The scenario file of a node, every value of its schema a ROS parameter."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter

from lbcs_ros.core import ScenarioError
from lbcs_ros.io.files import read_yaml
from lbcs_ros.ros.params import NodeParameters, StartupError
from lbcs_ros.scenario import Scenario, parse_scenario
from lbcs_ros.scenario.schema import scenario_leaves

# Scenario keys that may change while running (`ros2 param set`); the rest are read-only.
RUNTIME_KEYS = ("gains.", "detection.range", "detection.half_angle")


def _parameter_value(value: Any) -> Any:
    """A scenario value as a ROS parameter holds it: numbers as doubles, lists of doubles."""
    if isinstance(value, bool | str):
        return value
    if isinstance(value, int | float):
        return float(value)
    if (isinstance(value, list) and value
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)):
        return [float(v) for v in value]
    return None  # lists of disks (landmarks, obstacles): no ROS parameter type, file only


def _lookup(data: dict[str, Any], dotted: str) -> Any:
    node: Any = data
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


class ScenarioParameters:
    """The `scenario` file of a node, with every value of the schema a parameter.

    ``ros2 run lbcs_ros controller --ros-args -p scenario:=x.yaml -p gains.lambda:=0.1``.
    Every key of the schema that the file's model and rule can hold is declared, with the
    file's value or the schema's default (`lbcs_ros.scenario.schema.LEAVES`), and its range.
    Gains and the detection region can also be changed at run time; each change is validated
    as the whole scenario and refused with the validator's reason.
    """

    def __init__(self, params: NodeParameters,
                 on_change: Callable[[Scenario], None] | None = None,
                 skip: Sequence[str] = ()) -> None:
        node = self.node = params.node
        path = params.declare("scenario", "", "scenario YAML file")
        if not path:
            raise StartupError("parameter 'scenario' is not set: pass -p scenario:=FILE.yaml")
        self.path = Path(str(path))
        self.data = read_yaml(self.path, lambda where, why: StartupError(
            f"scenario: {where}: {why}"))
        if not isinstance(self.data, dict):
            raise StartupError(f"scenario: {self.path}: must be a mapping")
        overrides = node._parameter_overrides  # rclpy has no public view of them
        # The model and rule decide which keys exist; a derived default (the car's
        # protective radius, escape.alpha) comes from the scenario as the file resolves it.
        kinds = {key: (overrides[key].value if key in overrides else self.data.get(key))
                 for key in ("model", "rule")}
        resolved = self._parse({k: v for k, v in kinds.items() if v is not None})
        derived = {"robot_radius": resolved.robot_radius, "escape.alpha": resolved.escape.alpha,
                   "planning.alpha": resolved.planning.alpha}
        self.names: list[str] = []
        self.defaults: dict[str, Any] = {}
        for name, leaf in scenario_leaves(str(kinds["model"]), str(kinds["rule"])).items():
            if name in skip:
                continue
            value = _parameter_value(_lookup(self.data, name))
            explicit = value is not None
            if value is None:
                value = _parameter_value(derived.get(name, leaf.default))
            if value is None:
                continue  # required and missing: the validator has named it above
            if leaf.kind == "integer" and isinstance(value, float) and value.is_integer():
                value = int(value)
            numeric = leaf.kind in ("number", "integer") or isinstance(value, float)
            params.declare(name, value, "scenario: " + ("from the file" if explicit else
                                                        "schema default"),
                           lo=leaf.lo if numeric else None, hi=leaf.hi if numeric else None,
                           lo_open=leaf.lo_open, choices=leaf.choices,
                           read_only=not name.startswith(RUNTIME_KEYS))
            self.names.append(name)
            if not explicit:
                self.defaults[name] = value
        self.scenario = self._parse(self._overrides())
        self.on_change = on_change
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def _overrides(self, pending: Sequence[Parameter] = ()) -> dict[str, Any]:
        values = {name: self.node.get_parameter(name).value for name in self.names}
        values.update({p.name: p.value for p in pending if p.name in self.names})
        # A schema default is passed on only when changed: the file's own resolution of it
        # (e.g. escape.alpha from the gains) stays in force otherwise.
        return {name: (v if isinstance(v, bool | int | float | str) else list(v))
                for name, v in values.items()
                if name not in self.defaults or v != self.defaults[name]}

    def _parse(self, overrides: dict[str, Any]) -> Scenario:
        try:
            scenario = parse_scenario(self.data, overrides, source=str(self.path))
        except ScenarioError as exc:
            raise StartupError(f"scenario: {self.path}: {exc}") from None
        for warning in scenario.warnings:
            self.node.get_logger().warning(f"scenario: {self.path}: {warning}")
        return scenario

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        if not any(p.name in self.names for p in params):
            return SetParametersResult(successful=True)
        try:
            parse_scenario(self.data, self._overrides(params), source=str(self.path))
        except ScenarioError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        changed = [p for p in params if p.name in self.names]
        if not changed:
            return
        self.scenario = self._parse(self._overrides())
        self.node.get_logger().info(
            "scenario updated: " + ", ".join(f"{p.name}={p.value}" for p in changed))
        if self.on_change is not None:
            self.on_change(self.scenario)


def declare_control_point_offset(params: NodeParameters, scenario: Scenario,
                                 on_change: Callable[[float], None]) -> float:
    """`control_point_offset`, within the vehicle: |offset| <= its protective radius (the
    car's r_v, the point mass's r_a), since the odometry frame is a point of the vehicle."""
    reach = scenario.robot_radius
    return float(params.declare(
        "control_point_offset", 0.0, "distance (m) from the odometry frame forward to the "
        "vehicle centre (eta/2 for odometry at the rear axle), within robot_radius",
        lo=-reach, hi=reach, on_change=on_change))
