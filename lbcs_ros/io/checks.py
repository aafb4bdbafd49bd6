# SPDX-License-Identifier: Apache-2.0
"""The one set of input checks: mappings, keys, whole numbers and finite numbers.

Scenario files, sweep specs, the planner's arguments and node parameters all check their
input here, each raising its own error type (``field: reason``, one line) through a
`Checks` made with it.
"""

from __future__ import annotations

import difflib
import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from lbcs_ros.io.files import ErrorFactory


def kind(value: Any) -> str:
    """What a value is, as an error message names it."""
    return "nothing" if value is None else type(value).__name__


def is_number(value: Any) -> bool:
    """A real number (numpy's too), not a flag."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def unknown_key_hint(key: Any, allowed: Sequence[str]) -> str:
    """The tail of an "unknown key" error: the nearest allowed key, else all of them."""
    near = difflib.get_close_matches(str(key), allowed, n=1)
    return f" (did you mean '{near[0]}'?)" if near else f" (allowed: {', '.join(allowed)})"


def bounds_text(lo: float | None, hi: float | None, lo_open: bool = False) -> str:
    """``> 0 and <= 1``: the range [lo, hi] as messages and parameter descriptions say it."""
    low = "" if lo is None else f"{'>' if lo_open else '>='} {lo:g}"
    high = "" if hi is None else f"<= {hi:g}"
    return " and ".join(b for b in (low, high) if b)


def number_problem(value: Any, lo: float | None = None, hi: float | None = None,
                   lo_open: bool = False, limit: float | None = None,
                   shown: Callable[[Any], str] | None = None,
                   whole_range: bool = False) -> str | None:
    """Why `value` is not a finite number in [lo, hi] (and within +-limit); None if it is.

    `shown` writes the value into the "must be a number" reason (default: its kind, then
    its repr); the reason names the bound broken, or the whole range with `whole_range`.
    """
    if not is_number(value):
        text = shown(value) if shown is not None else f"{kind(value)} {value!r}"
        return f"must be a number, got {text}"
    x = float(value)
    if not math.isfinite(x):
        return f"must be finite, got {x}"
    if limit is not None and abs(x) > limit:  # squares and products stay finite
        return f"must be within +-{limit:g}, got {x:g}"
    low = lo is not None and (x <= lo if lo_open else x < lo)
    high = hi is not None and x > hi
    if low or high:
        broken = (lo, hi) if whole_range else (lo, None) if low else (None, hi)
        return f"must be {bounds_text(*broken, lo_open)}, got {x:g}"
    return None


class Checks:
    """The checks, raising `error(field, reason)`: ScenarioError, SweepError, ..."""

    def __init__(self, error: ErrorFactory, limit: float | None = None) -> None:
        self.error = error
        self.limit = limit  # the largest magnitude a number may have (None: any finite)

    def mapping(self, value: Any, where: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.error(where, f"must be a mapping, got {kind(value)}")
        return value

    def keys(self, mapping: Mapping[Any, Any], allowed: Sequence[str], where: str,
             hints: Mapping[str, str] | None = None) -> None:
        """Every key of `mapping` is allowed; `hints` replace the hint for a known mistake."""
        for key in mapping:
            if key not in allowed:
                hint = (hints or {}).get(str(key)) or unknown_key_hint(key, allowed)
                name = str(key) if str(key).isprintable() else repr(str(key))  # one line
                raise self.error(f"{where}.{name}" if where else name, f"unknown key{hint}")

    def require(self, mapping: Mapping[str, Any], key: str, where: str) -> Any:
        if key not in mapping:
            raise self.error(f"{where}.{key}" if where else key, "missing")
        return mapping[key]

    def whole(self, value: Any, where: str, lo: int) -> int:
        if isinstance(value, float) and value.is_integer() and abs(value) < 2.0**63:
            value = int(value)  # `1e5` is a float by YAML 1.2, and a whole number
        if isinstance(value, bool) or not isinstance(value, int) or value < lo:
            raise self.error(where, f"must be a whole number >= {lo}, got {value!r}")
        return value

    def number(self, value: Any, where: str, lo: float | None = None, hi: float | None = None,
               lo_open: bool = False) -> float:
        problem = number_problem(value, lo, hi, lo_open, self.limit)
        if problem is not None:
            raise self.error(where, problem)
        return float(value)

    def numbers(self, value: Any, where: str, size: int) -> list[float]:
        """A list of `size` numbers."""
        if not isinstance(value, list | tuple) or len(value) != size:
            raise self.error(where, f"must be a list of {size} numbers, got {value!r}")
        return [self.number(v, f"{where}[{i}]") for i, v in enumerate(value)]
