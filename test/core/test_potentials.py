# SPDX-License-Identifier: Apache-2.0
"""Gradients and Lyapunov derivatives checked against finite differences (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from lbcs_ros.core.controllers import kappa, steering_law
from lbcs_ros.core.potentials import (
    LyapunovField,
    Subsystem,
    landmark_attraction,
    obstacle_avoidance,
    target_attraction,
)
from lbcs_ros.core.vehicles import car_rates

OBSTACLES = np.array([[4.0, 3.0, 1.0], [-2.0, 5.0, 0.7], [1.0, -3.0, 1.5]])
coord = st.floats(-8.0, 8.0, allow_nan=False)
gain = st.floats(0.01, 2.0)


def make_field(gamma: float, epsilon: float, beta: float, obstacles: np.ndarray) -> LyapunovField:
    return LyapunovField((6.0, 6.0), gamma, epsilon, obstacles[:, :2], obstacles[:, 2],
                         np.full(len(obstacles), beta), robot_radius=0.3)


def clear_of_obstacles(field: LyapunovField, x: float, y: float) -> bool:
    return not field.has_obstacles or bool(np.min(field.barriers(x, y)) > 0.2)


def numeric_gradient(field: LyapunovField, x: float, y: float, sub: Subsystem,
                     h: float = 1e-6) -> tuple[float, float]:
    fx = (field.value(x + h, y, sub) - field.value(x - h, y, sub)) / (2 * h)
    fy = (field.value(x, y + h, sub) - field.value(x, y - h, sub)) / (2 * h)
    return fx, fy


def derivative_along(field: LyapunovField, sub: Subsystem, x: float, y: float, xd: float,
                     yd: float, h: float) -> float:
    """dL/dt along the velocity (xd, yd), as a central difference."""
    ahead = field.value(x + h * xd, y + h * yd, sub)
    behind = field.value(x - h * xd, y - h * yd, sub)
    return (ahead - behind) / (2 * h)


def close(a: float, b: float, scale: float, rel: float = 1e-5) -> bool:
    return abs(a - b) <= rel * max(1.0, abs(scale))


def test_potential_formulas() -> None:
    """(9), (10), (23), (24) at a hand-computed point."""
    assert landmark_attraction(1.0, 2.0, 4.0, 6.0) == 12.5
    assert target_attraction(1.0, 2.0, 4.0, 6.0, 0.0) == 12.5
    assert target_attraction(1.0, 2.0, 4.0, 6.0, 0.5**2) == 12.75
    assert obstacle_avoidance(1.0, 2.0, 4.0, 6.0, 0.5 * 3.0**2) == 0.5 * (25.0 - 9.0)


@settings(max_examples=300, deadline=None)
@given(x=coord, y=coord, lx=coord, ly=coord, alpha=st.floats(0.0, 2.0), gamma=gain,
       with_obstacles=st.booleans())
def test_gradient_matches_finite_difference(x, y, lx, ly, alpha, gamma, with_obstacles) -> None:
    """(14)-(15) without obstacles and (28)-(29) with them, against central differences."""
    obstacles = OBSTACLES if with_obstacles else OBSTACLES[:0]
    field = make_field(gamma, 0.1 if with_obstacles else 0.0, 0.05, obstacles)
    assume(clear_of_obstacles(field, x, y))
    sub = Subsystem(p=1, landmark=0, alpha=alpha, xl=lx, yl=ly)
    f, g = field.gradient(x, y, sub)
    nf, ng = numeric_gradient(field, x, y, sub)
    scale = abs(f) + abs(g) + field.value(x, y, sub)
    assert close(f, nf, scale) and close(g, ng, scale)


@settings(max_examples=200, deadline=None)
@given(x=coord, y=coord, lx=coord, ly=coord, alpha=gain, gamma=gain, mu=gain, varphi=gain)
def test_point_mass_lyapunov_derivative(x, y, lx, ly, alpha, gamma, mu, varphi) -> None:
    """Along (5) with (27), dL/dt = -(mu f^2 + varphi g^2), eq. (17)/(30).

    dL/dt is measured as a central difference of L along the closed-loop velocity.
    """
    field = make_field(gamma, 0.1, 0.05, OBSTACLES)
    assume(clear_of_obstacles(field, x, y))
    sub = Subsystem(p=1, landmark=0, alpha=alpha, xl=lx, yl=ly)
    f, g = field.gradient(x, y, sub)
    vx, vy = -mu * f, -varphi * g
    h = 1e-7 / max(1.0, math.hypot(vx, vy))
    dl = derivative_along(field, sub, x, y, vx, vy, h)
    expected = -(mu * f * f + varphi * g * g)
    assert close(dl, expected, expected, rel=1e-4)


@settings(max_examples=200, deadline=None)
@given(x=coord, y=coord, theta=st.floats(-math.pi, math.pi), lx=coord, ly=coord, alpha=gain,
       gamma=gain, v_max=st.floats(0.1, 3.0), chi=st.floats(0.1, 3.0))
def test_car_lyapunov_derivative(x, y, theta, lx, ly, alpha, gamma, v_max, chi) -> None:
    """Along (41) with (43)/(46), dL/dt = -(1/kappa)(v^2 + eta^2 w^2 / 4)."""
    eta = 4.0
    field = make_field(gamma, 0.1, 0.05, OBSTACLES)
    assume(clear_of_obstacles(field, x, y))
    sub = Subsystem(p=1, landmark=0, alpha=alpha, xl=lx, yl=ly)
    f, g = field.gradient(x, y, sub)
    v, w = steering_law(f, g, theta, eta, v_max, chi)
    xd, yd, _ = car_rates(theta, v, w, eta)
    h = 1e-6
    dl = derivative_along(field, sub, x, y, xd, yd, h)
    k = kappa(f, g, v_max, chi)
    expected = -(v * v + eta * eta * w * w / 4.0) / k
    assert close(dl, expected, expected, rel=1e-4)
    assert abs(v) <= v_max * (1 + 1e-12)  # (46)


@settings(max_examples=200, deadline=None)
@given(x=coord, y=coord, theta=st.floats(-math.pi, math.pi), alpha=gain, gamma=gain)
def test_car_centre_follows_retimed_gradient_flow(x, y, theta, alpha, gamma) -> None:
    """(44): under (43), the centre moves with x' = -kappa f, y' = -kappa g."""
    field = make_field(gamma, 0.1, 0.05, OBSTACLES)
    assume(clear_of_obstacles(field, x, y))
    sub = Subsystem(p=1, landmark=0, alpha=alpha, xl=1.0, yl=2.0)
    f, g = field.gradient(x, y, sub)
    control = steering_law(f, g, theta, 4.0, 1.0, 1.0)
    xd, yd, _ = car_rates(theta, *control, 4.0)
    k = kappa(f, g, 1.0, 1.0)
    assert math.isclose(xd, -k * f, rel_tol=1e-9, abs_tol=1e-12)
    assert math.isclose(yd, -k * g, rel_tol=1e-9, abs_tol=1e-12)
