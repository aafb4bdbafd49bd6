# SPDX-License-Identifier: Apache-2.0
"""`lbcs warm` compiles the entry points of the moving obstacles too: a node that first meets
them mid-run (the controller's first guarded command, the simulator's first step) would
otherwise compile them for seconds while a real-time simulator drives on."""

from __future__ import annotations

import subprocess
import sys

import pytest

from lbcs_ros.core import jit

_CHECK = """
from lbcs_ros.cli.warm import warm_kernels
from lbcs_ros.core import guard, integration, motion
warm_kernels()
kernels = [motion.place_obstacles, motion.moving_centres, guard.moving_guard_scale,
           integration.held_moving_contact, integration.segment_hits_disks]
missing = [k.__name__ for k in kernels if not k.signatures]
assert not missing, missing
"""


@pytest.mark.skipif(not jit.ENABLED, reason="LBCS_JIT=0: nothing is compiled")
def test_warm_compiles_the_moving_obstacles_entry_points() -> None:
    done = subprocess.run([sys.executable, "-c", _CHECK], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
