# SPDX-License-Identifier: Apache-2.0
"""Control laws: the point-mass velocity controllers (16)/(27) and the steering laws (43)/(46)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from lbcs_ros.core.vehicles import Control


def point_mass_law(f: float, g: float, mu: float, varphi: float) -> Control:
    """Eq. (16)/(27): v = -mu f, w = -varphi g, so dL/dt = -(mu f^2 + varphi g^2) (17)/(30)."""
    return -mu * f, -varphi * g


def kappa(f: float, g: float, v_max: float, chi: float) -> float:
    """Eq. (46): kappa = v_max / (chi + |f| + |g|), which bounds |v| by v_max."""
    return v_max / (chi + abs(f) + abs(g))


def steering_law(
    f: float, g: float, theta: float, eta: float, v_max: float, chi: float
) -> Control:
    """Eq. (43) with kappa (46).

    v = -kappa (f cos th + g sin th), w = (2 kappa / eta)(f sin th - g cos th); along (41)
    this gives dL/dt = -(1/kappa)(v^2 + eta^2 w^2 / 4).
    """
    k = kappa(f, g, v_max, chi)
    c = math.cos(theta)
    s = math.sin(theta)
    return -k * (f * c + g * s), (2.0 * k / eta) * (f * s - g * c)


def steering_angle(v: float, w: float, eta: float) -> float:
    """phi with tan(phi) = eta w / v (Section 9.2.3); +-pi/2 when turning on the spot."""
    if v == 0.0:
        return 0.0 if w == 0.0 else math.copysign(math.pi / 2.0, w)
    return math.atan(eta * w / v)


@dataclass(frozen=True)
class PointMassController:
    """The point-mass law (16)/(27) with its gains."""

    mu: float
    varphi: float

    def command(self, f: float, g: float, theta: float) -> Control:
        """World-frame velocity (v, w) for gradient (f, g)."""
        return point_mass_law(f, g, self.mu, self.varphi)


@dataclass(frozen=True)
class SteeringController:
    """The car's steering law (43) with kappa (46)."""

    eta: float
    v_max: float
    chi: float

    def command(self, f: float, g: float, theta: float) -> Control:
        """Speed v and yaw rate w for gradient (f, g) at heading theta."""
        return steering_law(f, g, theta, self.eta, self.v_max, self.chi)


def limit_speed(control: Control, model: str, v_max: float) -> Control:
    """Enforce a speed limit on a command, keeping its direction.

    For the car |v| <= v_max (both v and w scale, so the path does not change); for the
    point mass the velocity's norm. Scaling by a factor in [0, 1] keeps dL/dt <= 0.
    """
    if not math.isfinite(v_max):
        return control
    speed = abs(control[0]) if model == "car" else math.hypot(control[0], control[1])
    if speed <= v_max:
        return control
    scale = v_max / speed
    return control[0] * scale, control[1] * scale


def feasible_steering_law(
    f: float, g: float, theta: float, eta: float, v_max: float, chi: float, rho: float
) -> Control:
    """Steering laws (43)/(46) made to satisfy the steering limit (47), |w| <= |v| / rho.

    With A = f cos th + g sin th and B = f sin th - g cos th, (43) is v = -kappa A,
    w = (2 kappa / eta) B, and along (41) dL/dt = v A - (eta / 2) w B. This law keeps w
    = s (2 kappa / eta) B with s in [0, 1], and adds speed only *along descent*:

        v = -kappa A - sgn(A) delta,  delta >= 0   (sgn(0) = -1: forward when A = 0)

    so that dL/dt = -kappa A^2 - delta |A| - s kappa B^2 <= 0 everywhere. delta is the
    least extra speed that lets the wanted turn (s = 1) be made within (47), capped so
    |v| <= v_max; s is then the largest fraction of the turn (47) allows. Clipping w alone
    (delta = 0) stalls where A = 0, because turning then needs v = 0 (NOTES); here v = 0
    only where A = B = 0, i.e. where the gradient vanishes (the target or a local minimum),
    so dL/dt < 0 at every other point. When the car faces away from descent (A > 0) it
    reverses while it turns: the reversing manoeuvre needs no mode of its own.
    """
    k = kappa(f, g, v_max, chi)
    c = math.cos(theta)
    s_ = math.sin(theta)
    a = f * c + g * s_
    b = f * s_ - g * c
    w_wanted = (2.0 * k / eta) * b
    speed = min(v_max, max(k * abs(a), rho * abs(w_wanted)))
    v = -math.copysign(speed, a) if a != 0.0 else speed
    if w_wanted == 0.0:
        return v, 0.0
    scale = min(1.0, abs(v) / (rho * abs(w_wanted)))
    return v, w_wanted * scale


@dataclass(frozen=True)
class FeasibleSteeringController:
    """`feasible_steering_law`: (43)/(46) with the steering limit (47) enforced."""

    eta: float
    v_max: float
    chi: float
    rho: float

    def command(self, f: float, g: float, theta: float) -> Control:
        """Speed v and yaw rate w with |w| <= |v| / rho and dL/dt <= 0."""
        return feasible_steering_law(f, g, theta, self.eta, self.v_max, self.chi, self.rho)


def limit_acceleration(previous: Control, wanted: Control, dt: float, model: str,
                       max_accel: float, max_decel: float) -> Control:
    """The command nearest `wanted` that changes from `previous` within the rate limits.

    `max_accel` bounds how fast the speed may rise and `max_decel` how fast it may fall (m/s^2
    over the `dt` between the two commands; inf = no limit, and both inf return `wanted`
    itself). For the car, v moves toward the wanted v by at most max_decel dt while it slows
    (toward zero: through a reversal too) and max_accel dt while it speeds up; w is scaled by
    the same factor as v, clipped to [0, 1], so a held-back v keeps the command's curvature
    and the steering limit (47) holds if it held for `wanted`, and w is never amplified. For
    the point mass the change of the velocity vector is clipped in norm to max_accel dt, or
    to max_decel dt when the wanted speed is below the previous one.
    """
    if math.isinf(max_accel) and math.isinf(max_decel):
        return wanted
    if model == "car":
        p, v = previous[0], wanted[0]
        change = v - p
        slowing = (change < 0.0) if p > 0.0 else (change > 0.0) if p < 0.0 else False
        step = (max_decel if slowing else max_accel) * dt
        if abs(change) <= step:
            return wanted
        limited = p + math.copysign(step, change)
        scale = min(max(limited / v, 0.0), 1.0) if v != 0.0 else 1.0
        return limited, wanted[1] * scale
    dx, dy = wanted[0] - previous[0], wanted[1] - previous[1]
    slowing = math.hypot(*wanted) < math.hypot(*previous)
    step = (max_decel if slowing else max_accel) * dt
    change = math.hypot(dx, dy)
    if change <= step:
        return wanted
    scale = step / change
    return previous[0] + dx * scale, previous[1] + dy * scale


@dataclass(frozen=True)
class AccelerationLimits:
    """The scenario's `limits`: max_accel and max_decel in m/s^2, 0 = no limit.

    0 rather than inf stands for "none" so that each is a finite ROS parameter.
    """

    max_accel: float = 0.0
    max_decel: float = 0.0

    @property
    def enabled(self) -> bool:
        return self.max_accel > 0.0 or self.max_decel > 0.0

    def apply(self, previous: Control, wanted: Control, dt: float, model: str) -> Control:
        """`limit_acceleration` with these limits."""
        return limit_acceleration(previous, wanted, dt, model,
                                  self.max_accel if self.max_accel > 0.0 else math.inf,
                                  self.max_decel if self.max_decel > 0.0 else math.inf)
