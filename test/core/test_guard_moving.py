# SPDX-License-Identifier: Apache-2.0
"""The held-command guard and the safe step's contact tests with moving obstacles (issue 20,
lbcs_ros.core.motion) against a dense sampling of the relative motion."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from test_guard import SAMPLES, sampled_poses, table

from lbcs_ros.core.guard import moving_guard_scale
from lbcs_ros.core.motion import (
    MovingObstacle,
    corner_allowance,
    motion_data,
    moving_centre,
    moving_clearance,
    moving_contact,
    moving_step_clear,
    struck,
)
from lbcs_ros.core.potentials import OX, OY, REACH

pytestmark = pytest.mark.ros_free


def centres(motion, j: int, t0: float, t1: float,
            samples: int = SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """Obstacle j's centre at samples + 1 times of [t0, t1]: o(0) + v t at a constant
    velocity, else `moving_centre` one time after another."""
    times = np.linspace(t0, t1, samples + 1)
    if motion.count[j] == 0:
        return (motion.origin[j, 0] + motion.velocity[j, 0] * times,
                motion.origin[j, 1] + motion.velocity[j, 1] * times)
    pts = np.array([moving_centre(motion, j, float(t))[:2] for t in times])
    return pts[:, 0], pts[:, 1]


# A moving disk about the start: (bearing, gap, reach, its velocity's angle and speed).
mover = st.tuples(st.floats(-math.pi, math.pi), st.floats(2e-3, 4.0), st.floats(0.2, 2.5),
                  st.floats(-math.pi, math.pi), st.floats(0.0, 3.0))
worlds = st.fixed_dictionaries({
    "movers": st.lists(mover, min_size=1, max_size=4),
    "still": st.lists(st.tuples(st.floats(-math.pi, math.pi), st.floats(2e-3, 4.0),
                                st.floats(0.2, 2.5)), max_size=2),
    "car": st.booleans(),
    "eta": st.floats(0.5, 4.0),
    "pose": st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-math.pi, math.pi)),
    "v": st.floats(-3.0, 3.0),
    "w": st.floats(-3.0, 3.0) | st.just(0.0),
    "hold": st.floats(0.05, 2.0),
    "t": st.floats(0.0, 50.0),
    "margin": st.sampled_from([1e-4, 1e-3, 0.05]),
})


def world_of(world: dict) -> tuple[np.ndarray, object]:
    """FieldData.obstacles (still rows, then moving ones at t) and the MotionData."""
    x, y, _ = world["pose"]
    t = world["t"]
    rows, moving = [], []
    for bearing, gap, reach, heading, speed in world["movers"]:
        ox, oy = x + (gap + reach) * math.cos(bearing), y + (gap + reach) * math.sin(bearing)
        vx, vy = speed * math.cos(heading), speed * math.sin(heading)
        moving.append(MovingObstacle(reach, (ox - vx * t, oy - vy * t), (vx, vy)))
        rows.append((ox, oy, reach))  # REACH of the row: the obstacle's with the robot's
    still = table(world["still"], world["pose"]) if world["still"] else np.zeros((0, 5))
    obstacles = np.vstack([still, table(rows)])
    return obstacles, motion_data(len(still), tuple(moving))


@settings(max_examples=120, deadline=None)
@given(worlds)
def test_guarded_motion_stays_clear_of_moving_disks_over_the_hold(world: dict) -> None:
    obstacles, motion = world_of(world)
    car, eta, pose, hold, t = world["car"], world["eta"], world["pose"], world["hold"], world["t"]
    s = moving_guard_scale(obstacles, motion, t, car, eta, *pose, world["v"], world["w"],
                           hold, world["margin"])
    assert 0.0 <= s <= 1.0
    x, y = sampled_poses(car, eta, pose, s * world["v"], s * world["w"], hold)
    clear = math.inf
    for j in range(len(world["movers"])):
        ox, oy = centres(motion, j, t, t + hold)
        clear = min(clear, float(np.min(np.hypot(x - ox, y - oy)))
                    - obstacles[motion.first + j, REACH])
    still = obstacles[:motion.first]
    if len(still):
        gaps = np.hypot(x[:, None] - still[None, :, OX], y[:, None] - still[None, :, OY])
        clear = min(clear, float((gaps - still[None, :, REACH]).min()))
    start_struck = any(
        float(np.min(np.hypot(pose[0] - centres(motion, j, t, t + hold)[0],
                              pose[1] - centres(motion, j, t, t + hold)[1])))
        <= obstacles[motion.first + j, REACH] for j in range(len(world["movers"])))
    if s > 0.0 or not start_struck:  # a still robot that is struck stops: not its own
        assert clear > -1e-9, (s, clear)


@settings(max_examples=100, deadline=None)
@given(worlds)
def test_guard_keeps_the_full_command_when_the_disks_pass_far(world: dict) -> None:
    obstacles, motion = world_of(world)
    car, eta, pose, hold, t = world["car"], world["eta"], world["pose"], world["hold"], world["t"]
    far = 20.0 + 3.0 * hold * (3.0 + 2.0 * eta)
    obstacles[motion.first:, OX] += far  # every disk far off: nothing to scale for
    motion.origin[:, 0] += far
    assume(motion.first == 0)
    s = moving_guard_scale(obstacles, motion, t, car, eta, *pose, world["v"], world["w"],
                           hold, world["margin"])
    assert s == 1.0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=2, max_size=5,
                unique=True),
       st.floats(0.1, 3.0), st.floats(0.0, 30.0), st.floats(0.01, 1.0))
def test_a_loop_stays_within_the_corner_allowance_of_its_chord(
        points: list, speed: float, t0: float, h: float) -> None:
    loop = tuple((float(x), float(y)) for x, y in points)
    assume(all(math.dist(a, b) > 1e-3 for a, b in zip(loop, loop[1:] + loop[:1], strict=True)))
    motion = motion_data(0, (MovingObstacle(0.5, waypoints=loop, speed=speed),))
    ox, oy = centres(motion, 0, t0, t0 + h, 500)
    u = np.linspace(0.0, 1.0, 501)
    chord_x = ox[0] + u * (ox[-1] - ox[0])
    chord_y = oy[0] + u * (oy[-1] - oy[0])
    off = float(np.max(np.hypot(ox - chord_x, oy - chord_y)))
    assert off <= corner_allowance(motion, 0, t0, t0 + h) + 1e-9
    # and the speed along the loop is the given one
    _, _, vx, vy = moving_centre(motion, 0, t0)
    assert math.isclose(math.hypot(vx, vy), speed, rel_tol=1e-9)


def test_a_loop_is_periodic_and_starts_at_its_first_waypoint() -> None:
    loop = ((0.0, 0.0), (3.0, 0.0), (3.0, 4.0))
    motion = motion_data(0, (MovingObstacle(0.5, waypoints=loop, speed=2.0),))
    assert moving_centre(motion, 0, 0.0)[:2] == (0.0, 0.0)
    assert moving_centre(motion, 0, 1.0)[:2] == (2.0, 0.0)
    period = 12.0 / 2.0
    for t in (0.3, 1.7, 4.2):
        a, b = moving_centre(motion, 0, t), moving_centre(motion, 0, t + period)
        assert np.allclose(a, b, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(worlds, st.floats(0.0, 1.0))
def test_the_safe_step_test_and_the_contact_agree_with_sampling(world: dict,
                                                                fraction: float) -> None:
    obstacles, motion = world_of(world)
    pose, hold, t = world["pose"], world["hold"], world["t"]
    x0, y0 = pose[0], pose[1]
    x1, y1 = x0 + world["v"] * hold, y0 + world["w"] * hold
    x, y = sampled_poses(False, 1.0, pose, world["v"], world["w"], hold)
    gaps = []
    for j in range(len(world["movers"])):
        ox, oy = centres(motion, j, t, t + hold)
        gaps.append(np.hypot(x - ox, y - oy) - obstacles[motion.first + j, REACH])
    sampled = float(np.min(gaps))
    clear = moving_clearance(obstacles, motion, t, t + hold, x0, y0, x1, y1)
    assert abs(clear - sampled) < 1e-6 + 3.0 * hold * 4.0 / SAMPLES
    if moving_step_clear(obstacles, motion, t, t + hold, x0, y0, x1, y1, fraction):
        assert sampled > 0.0
    j, u, *_ = moving_contact(obstacles, motion, t, t + hold, x0, y0, x1, y1, 0.0)
    if sampled > 1e-6:
        assert j == -1
    elif sampled < -1e-6:
        assert j >= 0 and 0.0 <= u <= 1.0


def test_the_kind_of_a_contact() -> None:
    reach = 1.0
    # a robot standing still, the disk coming at it: struck
    motion = motion_data(0, (MovingObstacle(reach, (3.0, 0.0), (-2.0, 0.0)),))
    obstacles = table([(3.0, 0.0, reach)])
    j, u, nx, ny, cr, co = moving_contact(obstacles, motion, 0.0, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert j == 0 and math.isclose(u, 2.0 / 3.0) and (nx, ny) == (-1.0, 0.0)
    assert struck(cr, co)
    # the robot running away, caught: still struck
    j, _, _, _, cr, co = moving_contact(obstacles, motion, 0.0, 3.0, 0.0, 0.0, -1.0, 0.0, 0.0)
    assert j == 0 and struck(cr, co)
    # the robot driving into it as well: the robot's
    j, _, _, _, cr, co = moving_contact(obstacles, motion, 0.0, 1.5, 0.0, 0.0, 1.0, 0.0, 0.0)
    assert j == 0 and not struck(cr, co)
    # a still disk the robot drives into: the robot's
    still = motion_data(0, (MovingObstacle(reach, (3.0, 0.0), (0.0, 0.0)),))
    j, _, _, _, cr, co = moving_contact(obstacles, still, 0.0, 1.0, 0.0, 0.0, 2.5, 0.0, 0.0)
    assert j == 0 and not struck(cr, co)
