# SPDX-License-Identifier: Apache-2.0
"""Node parameters with a type, a range and a read-only flag, checked at start-up and run time.

One declaration path for every parameter of the nodes (`NodeParameters.declare`):
- the descriptor carries the range (FloatingPointRange / IntegerRange) and `read_only`, so
  `ros2 param describe` shows what a refusal enforces; a parameter whose change the node
  does not apply is read-only, so `ros2 param set` is refused;
- an integer is a valid double (`-p time_scale:=10`, `ros2 param set /controller v_max 1`):
  start-up overrides are converted before the declaration, run-time sets in rclpy's
  pre-set callback (rclpy checks the type against the descriptor before any other hook);
- every number must be finite and in range; a refusal is one line naming the parameter;
  a number's range is finite even where its own is open (the scenario's bound on every
  number, `MAX_NUMBER`), in the descriptor too;
- `refuse_unknown_overrides`: an override that names no parameter stops the start-up; a
  run-time set of one is refused with the same line (the name, the nearest valid one).
"""

from __future__ import annotations

import math
from array import array as _Array  # rclpy hands double arrays over as array.array
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.node import Node
from rclpy.parameter import Parameter

from lbcs_ros.io.checks import bounds_text, number_problem, unknown_key_hint
from lbcs_ros.io.limits import MAX_NUMBER

_INT64_MAX = 2**63 - 1


class StartupError(Exception):
    """A node cannot start as configured; the message is one line."""


class UnknownParameterError(ParameterNotDeclaredException):
    """A run-time set of a parameter the node does not have; the message is one line.

    A ParameterNotDeclaredException, so that rclpy's parameter services answer with this
    message (theirs reads "Invalid access to undeclared parameter(s): []": rclpy lists the
    names from a generator that its own any() has used up).
    """

    def __init__(self, message: str) -> None:
        Exception.__init__(self, message)


@dataclass(frozen=True)
class Spec:
    """What one parameter may hold: its default's type, and for numbers [lo, hi]."""

    default: Any
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple[str, ...] = ()
    texts: bool = False  # a list of strings (else a list default is one of numbers)

    @property
    def kind(self) -> str:
        d = self.default
        if self.texts:
            return "texts"
        if isinstance(d, bool):
            return "flag"
        if isinstance(d, int):
            return "integer"
        if isinstance(d, float):
            return "number"
        if isinstance(d, str):
            return "text"
        return "numbers"

    def bounds(self) -> str:
        return bounds_text(self.lo, self.hi, self.lo_open)

    def check(self, value: Any) -> Any:
        """`value` as this parameter's type, or ValueError with the reason (one line)."""
        kind = self.kind
        if kind == "flag":
            if not isinstance(value, bool):
                raise ValueError(f"must be true or false, got {_shown(value)}")
            return value
        if kind == "text":
            if not isinstance(value, str):
                raise ValueError(f"must be a string, got {_shown(value)}")
            if self.choices and value not in self.choices:
                raise ValueError(f"must be one of {', '.join(self.choices)}, got {value!r}")
            return value
        if kind == "texts":
            if isinstance(value, str | bytes) or not isinstance(value, Sequence) or not all(
                    isinstance(v, str) for v in value):
                raise ValueError(f"must be a list of strings, got {_shown(value)}")
            return list(value)
        if kind == "numbers":
            if isinstance(value, str | bytes) or not isinstance(value, Sequence | _Array):
                raise ValueError(f"must be a list of numbers, got {_shown(value)}")
            return [self._number(v) for v in value]
        if kind == "integer":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"must be a whole number, got {_shown(value)}")
            self._number(value)  # in range
            return value
        return self._number(value)

    def _number(self, value: Any) -> float:
        problem = number_problem(value, self.lo, self.hi, self.lo_open, limit=MAX_NUMBER,
                                 shown=_shown, whole_range=True)
        if problem is not None:
            raise ValueError(problem)
        return float(value)

    @property
    def array_type(self) -> Parameter.Type:
        """The array's type, which an empty default or set does not tell rclpy."""
        return Parameter.Type.STRING_ARRAY if self.texts else Parameter.Type.DOUBLE_ARRAY

    def descriptor(self, description: str, read_only: bool) -> ParameterDescriptor:
        text = description
        if self.bounds():
            text += f" ({self.bounds()})"
        if read_only:
            text += " [start-up only]"
        out = ParameterDescriptor(description=text, read_only=read_only)
        if self.kind == "number" or (self.kind == "numbers" and self.lo is not None):
            out.floating_point_range = [FloatingPointRange(
                from_value=max(-MAX_NUMBER, -math.inf if self.lo is None else self.lo),
                to_value=min(MAX_NUMBER, math.inf if self.hi is None else self.hi), step=0.0)]
        elif self.kind == "integer":
            out.integer_range = [IntegerRange(
                from_value=-_INT64_MAX if self.lo is None else math.ceil(self.lo),
                to_value=_INT64_MAX if self.hi is None else math.floor(self.hi), step=1)]
        if self.choices:
            out.additional_constraints = "one of: " + ", ".join(self.choices)
        return out


def _shown(value: Any) -> str:
    kind = {bool: "boolean", int: "integer", float: "double", str: "string"}.get(
        type(value), type(value).__name__)
    return f"{kind} {value!r}"


class NodeParameters:
    """The declared parameters of one node: specs, the one set of callbacks, the changes.

    `declare(..., on_change=f)` makes a parameter settable at run time (f gets the new,
    checked value after the set); without `on_change` it is read-only unless
    `read_only=False` is passed by a caller that applies changes itself (the scenario).
    """

    def __init__(self, node: Node) -> None:
        self.node = node
        self.specs: dict[str, Spec] = {}
        self.handlers: dict[str, Callable[[Any], None]] = {}
        self.declaring = False
        node.add_pre_set_parameters_callback(self._coerce)
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def declare(self, name: str, default: Any, description: str, *, lo: float | None = None,
                hi: float | None = None, lo_open: bool = False, choices: Sequence[str] = (),
                on_change: Callable[[Any], None] | None = None,
                read_only: bool | None = None, texts: bool = False) -> Any:
        spec = Spec(default, lo, hi, lo_open, tuple(choices), texts)
        overrides = self.node._parameter_overrides  # rclpy has no public view of them
        empty = spec.kind in ("numbers", "texts") and not default
        if name in overrides:
            given = overrides[name].value
            array = spec.kind in ("numbers", "texts")
            if given is None and array:
                given = []  # `[]` in a params file (`ros2 param dump`'s) arrives with no type
            try:
                value = spec.check(given)
            except ValueError as exc:
                raise StartupError(f"parameter {name}: {exc}") from None
            if array and not value:  # rclpy takes [] for bytes: declared by type, set below
                del overrides[name]
                empty = True
            else:
                overrides[name] = (Parameter(name, spec.array_type, value) if array
                                   else Parameter(name, value=value))
        else:
            try:
                spec.check(default)
            except ValueError as exc:  # a default of the scenario file, out of range
                raise StartupError(f"parameter {name}: {exc}") from None
        if read_only is None:
            read_only = on_change is None
        self.specs[name] = spec
        if on_change is not None:
            self.handlers[name] = on_change
        self.declaring = True  # rclpy runs the post-set callbacks for a declaration too
        try:
            # An empty list tells rclpy no type (it takes it as bytes): declare the type.
            value = self.node.declare_parameter(name, spec.array_type if empty else default,
                                                spec.descriptor(description, read_only)).value
            if empty and value is None:  # declared without a value: the empty default
                self.node.set_parameters([Parameter(name, spec.array_type, [])])
                value = []
        finally:
            self.declaring = False
        return list(value) if spec.kind in ("numbers", "texts") else value

    def _coerce(self, params: list[Parameter]) -> list[Parameter]:
        # rclpy runs this before its own check for undeclared names: refuse them here, by name.
        if not self.node._allow_undeclared_parameters:  # rclpy has no public view of it
            unknown = [p.name for p in params if not self.node.has_parameter(p.name)]
            if unknown:
                raise UnknownParameterError(self.unknown(unknown[0]))
        out = []
        for p in params:
            spec = self.specs.get(p.name)
            if (spec is not None and p.type_ == Parameter.Type.INTEGER
                    and spec.kind == "number"):
                p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            elif (spec is not None and p.type_ == Parameter.Type.STRING
                  and spec.kind == "number"):
                # `ros2 param set NODE x nan` sends the string 'nan' (YAML has only .nan),
                # and '1e3' too: a number in words is a number, checked as one below.
                try:
                    p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
                except ValueError:
                    pass  # rclpy refuses it: wrong type
            elif (spec is not None and spec.kind in ("numbers", "texts") and not p.value
                  and p.type_ in (Parameter.Type.BYTE_ARRAY, Parameter.Type.BOOL_ARRAY,
                                  Parameter.Type.INTEGER_ARRAY, Parameter.Type.STRING_ARRAY,
                                  Parameter.Type.DOUBLE_ARRAY)):
                p = Parameter(p.name, spec.array_type, [])  # [] tells no type: the spec's
            elif (spec is not None and p.type_ == Parameter.Type.INTEGER_ARRAY
                  and spec.kind == "numbers"):
                p = Parameter(p.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in p.value])
            out.append(p)
        return out

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            spec = self.specs.get(p.name)
            if spec is None or (self.declaring and p.type_ == Parameter.Type.NOT_SET):
                continue  # an empty array declared by its type, set to [] right after
            try:
                spec.check(p.value)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=f"{p.name}: {exc}")
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        if self.declaring:
            return
        for p in params:
            handler = self.handlers.get(p.name)
            if handler is not None:
                value = self.specs[p.name].check(p.value)
                handler(value)
                self.node.get_logger().info(f"parameter {p.name} set to {value}")

    def refuse_unknown_overrides(self) -> None:
        """At the end of start-up: an override that no declaration took is an error."""
        unknown = sorted(set(self.node._parameter_overrides) - set(self.node._parameters))
        if unknown:
            raise StartupError(self.unknown(unknown[0]))

    def unknown(self, name: str) -> str:
        """The one line for `name`, which this node does not have: the nearest name, or all."""
        names = sorted(self.node._parameters)
        hint = unknown_key_hint(name, names)
        if "allowed" not in hint:
            hint += f"; valid: {', '.join(names)}"
        return f"parameter {name}: no such parameter of {self.node.get_name()}{hint}"
