# SPDX-License-Identifier: Apache-2.0
"""Control laws: the point-mass velocity controllers (16)/(27) and the steering laws (43)/(46).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from lbcs_ros.core.jit import inline, jit
from lbcs_ros.core.vehicles import Control

# LawData.kind: the point-mass law (27), the steering law (43)/(46), the feasible law.
POINT_MASS_LAW, STEERING_LAW, FEASIBLE_LAW = 0, 1, 2


class LawData(NamedTuple):
    """One world's control law as the kernels take it (`kind`: POINT_MASS_LAW, ...).

    `v_max` is the law's own (46); `speed_limit` the limit on top of it (inf for none).
    """

    kind: int
    mu: float = 1.0
    varphi: float = 1.0
    eta: float = 1.0
    v_max: float = math.inf
    chi: float = 1.0
    rho: float = 1.0
    speed_limit: float = math.inf

    @property
    def model(self) -> str:
        return "point_mass" if self.kind == POINT_MASS_LAW else "car"


@inline
def point_mass_law(f: float, g: float, mu: float, varphi: float) -> tuple[float, float]:
    """Eq. (16)/(27): v = -mu f, w = -varphi g, so dL/dt = -(mu f^2 + varphi g^2) (17)/(30)."""
    return -mu * f, -varphi * g


@inline
def kappa(f: float, g: float, v_max: float, chi: float) -> float:
    """Eq. (46): kappa = v_max / (chi + |f| + |g|), which bounds |v| by v_max."""
    return v_max / (chi + abs(f) + abs(g))


@inline
def steering_law(f: float, g: float, theta: float, eta: float, v_max: float,
                 chi: float) -> tuple[float, float]:
    """Eq. (43) with kappa (46).

    v = -kappa (f cos th + g sin th), w = (2 kappa / eta)(f sin th - g cos th); along (41)
    this gives dL/dt = -(1/kappa)(v^2 + eta^2 w^2 / 4).
    """
    k = kappa(f, g, v_max, chi)
    c, s = math.cos(theta), math.sin(theta)
    return -k * (f * c + g * s), (2.0 * k / eta) * (f * s - g * c)


@inline
def feasible_steering_law(f: float, g: float, theta: float, eta: float, v_max: float,
                          chi: float, rho: float) -> tuple[float, float]:
    """Steering laws (43)/(46) made to satisfy the steering limit (47), |w| <= |v| / rho.

    With A = f cos th + g sin th, B = f sin th - g cos th, (43) is v = -kappa A, w = (2 kappa
    / eta) B, and along (41) dL/dt = v A - (eta / 2) w B. This law keeps w = s (2 kappa /
    eta) B, s in [0, 1], and adds speed along descent only, v = -kappa A - sgn(A) delta
    (sgn(0) = -1), so dL/dt = -kappa A^2 - delta |A| - s kappa B^2 <= 0: delta is the least
    extra speed (|v| <= v_max) that lets the turn be made within (47), s the largest part of
    it (47) then allows. v = 0 only where the gradient vanishes (clipping w alone stalls at
    A = 0, NOTES); facing away from descent (A > 0) the car reverses while it turns.
    """
    k = kappa(f, g, v_max, chi)
    c, s_ = math.cos(theta), math.sin(theta)
    a = f * c + g * s_
    b = f * s_ - g * c
    w_wanted = (2.0 * k / eta) * b
    speed = min(v_max, max(k * abs(a), rho * abs(w_wanted)))
    v = -math.copysign(speed, a) if a != 0.0 else speed
    if w_wanted == 0.0:
        return v, 0.0
    scale = min(1.0, abs(v) / (rho * abs(w_wanted)))
    return v, w_wanted * scale


@inline
def steering_angle(v: float, w: float, eta: float) -> float:
    """phi with tan(phi) = eta w / v (Section 9.2.3); +-pi/2 when turning on the spot."""
    if v == 0.0:
        return 0.0 if w == 0.0 else math.copysign(math.pi / 2.0, w)
    return math.atan(eta * w / v)


@inline
def limit_speed(v: float, w: float, car: bool, v_max: float) -> tuple[float, float]:
    """Enforce a speed limit on a command, keeping its direction.

    For the car |v| <= v_max (both v and w scale, so the path does not change); for the
    point mass the velocity's norm. Scaling by a factor in [0, 1] keeps dL/dt <= 0.
    """
    if not math.isfinite(v_max):
        return v, w
    speed = abs(v) if car else math.hypot(v, w)
    if speed <= v_max:
        return v, w
    scale = v_max / speed
    return v * scale, w * scale


@inline
def control_law(law: LawData, f: float, g: float, theta: float) -> tuple[float, float]:
    """The command of `law` for gradient (f, g) at heading theta, speed limit enforced."""
    if law.kind == POINT_MASS_LAW:
        v, w = point_mass_law(f, g, law.mu, law.varphi)
    elif law.kind == STEERING_LAW:
        v, w = steering_law(f, g, theta, law.eta, law.v_max, law.chi)
    else:
        v, w = feasible_steering_law(f, g, theta, law.eta, law.v_max, law.chi, law.rho)
    return limit_speed(v, w, law.kind != POINT_MASS_LAW, law.speed_limit)


@jit
def limit_acceleration(pv: float, pw: float, v: float, w: float, dt: float, car: bool,
                       max_accel: float, max_decel: float) -> tuple[float, float]:
    """The command nearest (v, w) that changes from (pv, pw) within the rate limits.

    m/s^2 over `dt` (inf: no limit). The car's v moves toward the wanted v by at most
    max_decel dt while it slows (through a reversal too), max_accel dt while it speeds up, and
    w scales with v (factor in [0, 1]: the curvature and (47) are kept). The point mass's
    velocity change is clipped in norm to max_accel dt (max_decel dt when slowing).
    """
    if math.isinf(max_accel) and math.isinf(max_decel):
        return v, w
    if car:
        change = v - pv
        slowing = (change < 0.0) if pv > 0.0 else (change > 0.0) if pv < 0.0 else False
        step = (max_decel if slowing else max_accel) * dt
        if abs(change) <= step:
            return v, w
        limited = pv + math.copysign(step, change)
        scale = min(max(limited / v, 0.0), 1.0) if v != 0.0 else 1.0
        return limited, w * scale
    dx, dy = v - pv, w - pw
    slowing = math.hypot(v, w) < math.hypot(pv, pw)
    step = (max_decel if slowing else max_accel) * dt
    change = math.hypot(dx, dy)
    if change <= step:
        return v, w
    scale = step / change
    return pv + dx * scale, pw + dy * scale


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

    @property
    def bounds(self) -> tuple[float, float]:
        """(max_accel, max_decel) with inf for "no limit", as `limit_acceleration` takes them."""
        return (float(self.max_accel) if self.max_accel > 0.0 else math.inf,
                float(self.max_decel) if self.max_decel > 0.0 else math.inf)

    def apply(self, previous: Control, wanted: Control, dt: float, model: str) -> Control:
        """`limit_acceleration` with these limits."""
        return limit_acceleration(float(previous[0]), float(previous[1]), float(wanted[0]),
                                  float(wanted[1]), float(dt), model == "car", *self.bounds)
