# SPDX-License-Identifier: Apache-2.0
"""What the robot senses, without ROS: stamped transforms (transforms), laser scans as points
in the odom frame (scan), the simulated lidar (lidar), the obstacle layer (obstacle_layer)
and the cells a ray crosses (raster). Above core and maps, below planning/scenario and
runtime; docs/scans.md.

The kernels here inline functions of other files of this folder (raster), and numba checks a
cached kernel against its own file only: the folder's cached kernels are discarded when any
of its sources changed, as the core's are (`lbcs_ros.core.kernel_cache`).
"""

from pathlib import Path

from lbcs_ros.core import jit
from lbcs_ros.core.kernel_cache import discard_stale

if jit.ENABLED:
    discard_stale(Path(__file__).resolve().parent)
