# SPDX-License-Identifier: Apache-2.0
"""A goal kept in the frame it was given in (e.g. `map`) and re-expressed in odom whenever
localization moves map -> odom (/tf), so the robot heads where the goal is on the map."""

from __future__ import annotations

from dataclasses import dataclass

from lbcs_ros.perception.transforms import Pose2D, TransformBuffer


@dataclass(frozen=True)
class FramedGoal:
    """A goal position (x, y) in `frame`."""

    frame: str
    x: float
    y: float

    def in_frame(self, buffer: TransformBuffer, odom_frame: str, stamp_ns: int | None
                 ) -> tuple[float, float]:
        """The goal in `odom_frame` at `stamp_ns` (None: the latest transform): odom ->
        frame applied to the goal; the goal itself when it is given in odom."""
        if self.frame == odom_frame:
            return self.x, self.y
        t: Pose2D = buffer.lookup_2d(odom_frame, self.frame, stamp_ns)
        p = t.apply([[self.x, self.y]])[0]
        return float(p[0]), float(p[1])
