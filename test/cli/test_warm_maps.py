# SPDX-License-Identifier: Apache-2.0
"""`lbcs warm` compiles the planner's and the maps' kernels too (a first plan on a map would
otherwise compile them, for several seconds, in a node or a run)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from lbcs_ros.core import jit

_CHECK = """
from lbcs_ros.cli.warm import warm_kernels
from lbcs_ros.maps import cover, reach
from lbcs_ros.planning import paths
warm_kernels()
kernels = [paths._free_tangents, paths._overlaps_kernel, paths._segments_free_kernel,
           cover._rectangles, reach._segments_clearance]
missing = [k.__name__ for k in kernels if not k.signatures]
assert not missing, missing
"""


@pytest.mark.skipif(not jit.ENABLED, reason="LBCS_JIT=0: nothing is compiled")
def test_warm_compiles_the_planner_and_map_kernels() -> None:
    done = subprocess.run([sys.executable, "-c", _CHECK], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
