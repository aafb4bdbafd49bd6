# SPDX-License-Identifier: Apache-2.0
"""Vehicle models: the point mass (5) and the car-like vehicle (41).

A state is (x, y, theta), the vehicle's centre and heading; the point mass keeps its heading
and is driven by its world-frame velocity (v, w) = (x', y') (Section 5's v and w).
"""

from __future__ import annotations

import math

from lbcs_ros.core.jit import inline

State = tuple[float, float, float]
Control = tuple[float, float]


@inline
def point_mass_rates(v: float, w: float) -> tuple[float, float, float]:
    """Eq. (4)/(5): x' = v, y' = w; the heading does not change."""
    return v, w, 0.0


@inline
def car_rates(theta: float, v: float, w: float, eta: float) -> tuple[float, float, float]:
    """Eq. (41): x' = v cos th - (eta/2) w sin th, y' = v sin th + (eta/2) w cos th, th' = w."""
    c, s = math.cos(theta), math.sin(theta)
    half = 0.5 * eta * w
    return v * c - half * s, v * s + half * c, w


def protective_radius(eta: float, axle_length: float, eps1: float, eps2: float) -> float:
    """r_v of Section 9.1: the smallest circle about the centre enclosing the car and clearances."""
    return 0.5 * math.hypot(2.0 * eps1 + eta, 2.0 * eps2 + axle_length)
