# SPDX-License-Identifier: Apache-2.0
"""The held-command guard (lbcs_ros.core.guard) against a dense sampling of the motion."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from lbcs_ros.core.controllers import STEERING_LAW, LawData
from lbcs_ros.core.guard import guard_scale, held_pose, motion_clearance
from lbcs_ros.core.integration import plant_rk4
from lbcs_ros.core.potentials import BETA, HALF_REACH2, OX, OY, REACH, FieldData

pytestmark = pytest.mark.ros_free

SAMPLES = 4000


def table(disks: list[tuple[float, float, float]],
          about: tuple[float, ...] | None = None) -> np.ndarray:
    """FieldData.obstacles of disks (x, y, reach), or (bearing, gap, reach) `about` a pose."""
    if about is not None:
        disks = [(about[0] + (gap + reach) * math.cos(bearing),
                  about[1] + (gap + reach) * math.sin(bearing), reach)
                 for bearing, gap, reach in disks]
    out = np.zeros((len(disks), 5))
    for k, (x, y, reach) in enumerate(disks):
        out[k, OX], out[k, OY], out[k, REACH] = x, y, reach
        out[k, HALF_REACH2], out[k, BETA] = 0.5 * reach * reach, 1e-3
    return out


def sampled_poses(car: bool, eta: float, pose: tuple[float, ...], v: float, w: float,
                  t: float) -> tuple[np.ndarray, np.ndarray]:
    """SAMPLES + 1 centres along the motion, from the rear axle's circle (not `held_pose`)."""
    x0, y0, th0 = pose
    times = np.linspace(0.0, t, SAMPLES + 1)
    if not car:
        return x0 + v * times, y0 + w * times
    th = th0 + w * times
    half = 0.5 * eta
    qx, qy = x0 - half * math.cos(th0), y0 - half * math.sin(th0)
    if abs(w * t) < 1e-12:
        qx, qy = qx + v * times * math.cos(th0), qy + v * times * math.sin(th0)
    else:
        qx = qx + v / w * (np.sin(th) - math.sin(th0))
        qy = qy - v / w * (np.cos(th) - math.cos(th0))
    return qx + half * np.cos(th), qy + half * np.sin(th)


def sampler_rounding(car: bool, v: float, w: float) -> float:
    """How far `sampled_poses` may be off: v / w times the rounding of a sine."""
    return 1e-15 * abs(v / w) if car and w != 0.0 else 0.0


def sampled_clearance(obstacles: np.ndarray, car: bool, eta: float, pose: tuple[float, ...],
                      v: float, w: float, t: float) -> float:
    """min over the sampled centres of min_k |x - o_k| - reach_k."""
    x, y = sampled_poses(car, eta, pose, v, w, t)
    gaps = (np.hypot(x[:, None] - obstacles[None, :, OX], y[:, None] - obstacles[None, :, OY])
            - obstacles[None, :, REACH])
    return float(gaps.min())


# Disks about the start: (bearing, gap from the start to the disk's reach, reach).
disk = st.tuples(st.floats(-math.pi, math.pi), st.floats(2e-3, 4.0), st.floats(0.2, 2.5))
worlds = st.fixed_dictionaries({
    "disks": st.lists(disk, min_size=1, max_size=6),
    "car": st.booleans(),
    "eta": st.floats(0.5, 4.0),
    "pose": st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-math.pi, math.pi)),
    "v": st.floats(-3.0, 3.0),
    "w": st.floats(-3.0, 3.0) | st.just(0.0) | st.floats(-1e-7, 1e-7),
    "hold": st.floats(0.05, 3.0),
    "margin": st.sampled_from([1e-4, 1e-3, 0.05]),
})


@settings(max_examples=200, deadline=None)
@given(worlds)
def test_guarded_motion_stays_outside_every_obstacle_and_is_tight(world: dict) -> None:
    obstacles = table(world["disks"], world["pose"])
    car, eta, pose, hold = world["car"], world["eta"], world["pose"], world["hold"]
    start = sampled_clearance(obstacles, car, eta, pose, 0.0, 0.0, 0.0)
    assume(start > 1e-3)
    s = guard_scale(obstacles, car, eta, *pose, world["v"], world["w"], hold, world["margin"])
    assert 0.0 <= s <= 1.0
    v, w = s * world["v"], s * world["w"]
    clear = sampled_clearance(obstacles, car, eta, pose, v, w, hold)
    off = sampler_rounding(car, world["v"], world["w"]) + 1e-9
    # W_k > 0 all along the held motion, and by about the margin (half the gap, if nearer)
    assert clear > 0.5 * min(world["margin"], 0.5 * start) - off
    if s < 1.0:  # no more careful than the margin (a chord: one sagitta off the arc)
        sag = sagitta(car, eta, world["v"], world["w"], hold)
        assert clear <= world["margin"] + 2.0 * sag + off


def sagitta(car: bool, eta: float, v: float, w: float, hold: float) -> float:
    """How far a turn too slight for the guard's arc (it takes the chord) is off it."""
    length = math.hypot(v, 0.5 * eta * w) * hold
    turn = abs(w) * hold if car else 0.0
    return 0.125 * length * turn + 1e-12 if turn * length < 1e-5 else 0.0


@settings(max_examples=200, deadline=None)
@given(worlds)
def test_motion_clearance_is_the_least_over_the_whole_motion(world: dict) -> None:
    obstacles = table(world["disks"], world["pose"])
    args = (world["car"], world["eta"], *world["pose"], world["v"], world["w"], world["hold"])
    exact = motion_clearance(obstacles, *args)
    sampled = sampled_clearance(obstacles, args[0], args[1], world["pose"], *args[5:])
    step = math.hypot(world["v"], world["w"] * world["eta"]) * world["hold"] / SAMPLES
    sag = sagitta(world["car"], world["eta"], world["v"], world["w"], world["hold"])
    off = sampler_rounding(world["car"], world["v"], world["w"]) + 1e-9
    assert exact <= sampled + off
    assert exact >= sampled - step - 2.0 * sag - off  # between two samples: half a step


@pytest.mark.parametrize("w", [0.7, -0.3, 0.0, 1e-9])
def test_held_pose_is_the_plant_under_a_held_twist(w: float) -> None:
    law = LawData(STEERING_LAW, eta=4.0, v_max=1.0)
    field = FieldData(25.0, 25.0, 0.05, 0.0, np.zeros((0, 5)))
    pose = (3.0, 2.0, 0.4)
    rk4 = plant_rk4(field, law, *pose, 0.9, 0.0, w, 0.1)
    exact = held_pose(True, 4.0, *pose, 0.9, w, 0.1)
    assert np.allclose(rk4, exact, rtol=0.0, atol=1e-8)  # RK4's error, far below the margin


def test_a_wall_ahead_scales_to_the_margin_and_a_turn_keeps_its_curvature() -> None:
    # A car heading +x at the origin towards a disk whose reach ends 1 m ahead.
    obstacles = table([(3.0, 0.0, 2.0)])
    s = guard_scale(obstacles, True, 4.0, 0.0, 0.0, 0.0, 2.0, 0.0, 1.0, 1e-3)
    assert s == pytest.approx((1.0 - 1e-3) / 2.0, abs=1e-12)
    # Turning: the scaled (s v, s w) has the same v / w, so the same arc, only shorter.
    s = guard_scale(obstacles, True, 4.0, 0.0, 0.0, 0.0, 2.0, 0.5, 1.0, 1e-3)
    assert 0.0 < s < 1.0
    end = held_pose(True, 4.0, 0.0, 0.0, 0.0, 2.0 * s, 0.5 * s, 1.0)
    assert motion_clearance(obstacles, True, 4.0, *end, 0.0, 0.0, 0.0) == pytest.approx(
        1e-3, abs=1e-9)
    # Inside an obstacle already: stop; no obstacle near: untouched.
    assert guard_scale(obstacles, True, 4.0, 2.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1e-3) == 0.0
    assert guard_scale(obstacles, False, 4.0, -10.0, 0.0, 0.0, -1.0, 0.3, 1.0, 1e-3) == 1.0
