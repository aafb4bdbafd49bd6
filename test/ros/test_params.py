# SPDX-License-Identifier: Apache-2.0
"""Parameter specs: integers taken as doubles, the rest refused, ranges in the descriptor."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("rclpy")

from lbcs_ros.ros.params import Spec


def test_parameter_specs_take_integers_as_doubles_and_refuse_the_rest() -> None:
    v_max = Spec(1.0, lo=0.0)
    assert v_max.check(2) == 2.0 and isinstance(v_max.check(2), float)
    for bad, why in ((math.inf, "must be finite, got inf"), (math.nan, "must be finite"),
                     (-1, "must be >= 0, got -1"), ("abc", "must be a number, got string"),
                     (True, "must be a number, got boolean")):
        with pytest.raises(ValueError, match=why):
            v_max.check(bad)
    assert Spec(3, lo=0).check(4) == 4
    with pytest.raises(ValueError, match="whole number"):
        Spec(3, lo=0).check(4.5)
    with pytest.raises(ValueError, match="one of reliable, best_effort"):
        Spec("reliable", choices=("reliable", "best_effort")).check("fast")
    described = v_max.descriptor("limit", read_only=False)
    assert described.floating_point_range[0].from_value == 0.0
    # Every number's range is finite: the scenario's bound where its own is open.
    assert described.floating_point_range[0].to_value == 1e12
    with pytest.raises(ValueError, match=r"must be within \+-1e\+12, got 2e\+12"):
        v_max.check(2e12)
