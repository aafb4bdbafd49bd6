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
