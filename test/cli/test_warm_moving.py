# SPDX-License-Identifier: Apache-2.0
"""`lbcs warm` compiles the entry points of the moving obstacles too: a node that first meets
them mid-run (the controller's first guarded command, the simulator's first step) would
otherwise compile them for seconds while a real-time simulator drives on."""

from __future__ import annotations

import pytest
from warm_check import assert_warm_compiles

from lbcs_ros.core import jit


@pytest.mark.skipif(not jit.ENABLED, reason="LBCS_JIT=0: nothing is compiled")
def test_warm_compiles_the_moving_obstacles_entry_points() -> None:
    assert_warm_compiles([
        ("lbcs_ros.core.motion", "place_obstacles"), ("lbcs_ros.core.motion", "moving_centres"),
        ("lbcs_ros.core.guard", "moving_guard_scale"),
        ("lbcs_ros.core.integration", "held_moving_contact"),
        ("lbcs_ros.core.integration", "segment_hits_disks")])
