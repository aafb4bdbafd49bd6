# SPDX-License-Identifier: Apache-2.0
"""The controller node's stall watch over the poses it is sent (ROS-free).

The test itself is the core's `stall.at_rest`, the one the integrator's window applies;
this keeps the window over a stream of samples of any spacing.
"""

from __future__ import annotations

from collections import deque

from lbcs_ros.core.stall import StallSettings, at_rest


class StallDetector:
    """Watches the last `dwell` seconds: stalled when, all that time away from the target,
    the mean velocity (net displacement / dwell) and the mean gradient of L are both below
    their thresholds.

    Means over the window, not instantaneous values: at rest against a stiff barrier a
    fixed-step integrator jitters about the equilibrium, and the jitter alone can keep the
    instantaneous speed and gradient above any fixed threshold.
    """

    def __init__(self, settings: StallSettings) -> None:
        self.settings = settings
        self.window: deque[tuple[float, float, float, float, float]] = deque()
        self.sums = [0.0, 0.0]

    def reset(self) -> None:
        self.window.clear()
        self.sums = [0.0, 0.0]

    def update(self, t: float, in_target: bool, x: float, y: float, f: float,
               g: float) -> bool:
        """Add the sample at time t; True once the robot has been at rest for `dwell`."""
        s = self.settings
        if not s.enabled or in_target:
            self.reset()
            return False
        w = self.window
        w.append((t, x, y, f, g))
        self.sums[0] += f
        self.sums[1] += g
        while len(w) > 1 and t - w[1][0] >= s.dwell:
            _, _, _, f0, g0 = w.popleft()
            self.sums[0] -= f0
            self.sums[1] -= g0
        return at_rest(x - w[0][1], y - w[0][2], t - w[0][0], self.sums[0], self.sums[1],
                       len(w), s.speed, s.gradient, s.dwell)
