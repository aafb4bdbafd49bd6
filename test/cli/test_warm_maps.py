# SPDX-License-Identifier: Apache-2.0
"""`lbcs warm` compiles the planner's and the maps' kernels too (a first plan on a map would
otherwise compile them, for several seconds, in a node or a run)."""

from __future__ import annotations

import pytest
from warm_check import assert_warm_compiles

from lbcs_ros.core import jit


@pytest.mark.skipif(not jit.ENABLED, reason="LBCS_JIT=0: nothing is compiled")
def test_warm_compiles_the_planner_and_map_kernels() -> None:
    assert_warm_compiles([
        ("lbcs_ros.planning.paths", "_free_tangents"),
        ("lbcs_ros.planning.paths", "_overlaps_kernel"),
        ("lbcs_ros.planning.paths", "_segments_free_kernel"),
        ("lbcs_ros.maps.cover", "_rectangles"), ("lbcs_ros.maps.reach", "_segments_clearance")])
