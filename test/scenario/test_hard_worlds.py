# SPDX-License-Identifier: Apache-2.0
"""Issue 18's acceptance on a seeded sample of the hard worlds (`hard_worlds`); all 440 of
them: `scripts/hard_worlds.py` (bench/results/hard_worlds.json)."""

from __future__ import annotations

import math

import hard_worlds as hw
import numpy as np
import pytest

from lbcs_ros.core import UnreachableError
from lbcs_ros.scenario import parse_scenario

PER_FAMILY = 2  # 16 worlds: every family, both models; about a minute of CPU in 3 modes


def test_the_flood_fill_proves_both_ways_and_says_when_it_cannot() -> None:
    # A wall of disks of radius 1 with one gap of the robot's diameter + delta, in a box:
    # the only way from left to right. Cells of clearance > s (half a cell's diagonal)
    # must cross the gap for the proof of a way, so it needs delta/2 > s + CELL/2 at worst;
    # within s of the diameter neither proof holds.
    r, s = hw.POINT_MASS_RADIUS, 0.5 * math.sqrt(2.0) * hw.CELL
    for delta, verdict in ((2.0 * (s + hw.CELL), hw.TRAVERSABLE),
                           (-2.0 * (s + hw.CELL), hw.UNTRAVERSABLE),
                           (0.2 * s, hw.UNDECIDED), (-0.2 * s, hw.UNDECIDED),
                           (0.6, hw.TRAVERSABLE), (-0.05, hw.UNTRAVERSABLE)):
        disks = hw.box_disks(12.0) + hw.wall_disks(6.0, 12.0, 1.0, 2.0 * r + delta, 0.5)
        got = hw.flood_fill(np.asarray(disks), r, (3.0, 6.0), (9.0, 6.0))
        assert got == verdict, (delta, got)


def test_the_drawn_gap_worlds_are_traversable_exactly_when_the_gap_fits() -> None:
    for model in hw.MODELS:
        for i in range(6):
            world = hw.draw("gap", model, i)
            assert (world.verdict == hw.TRAVERSABLE) == (world.gaps[0] > 0.0), world.name


def test_the_families_are_drawn_as_specified() -> None:
    for model in hw.MODELS:
        r = hw.robot_radius(model)
        facing = hw.draw("facing", model, 0)
        ahead = hw.clearance(facing.obstacles, r, *facing.start[:2])
        assert 0.05 <= ahead <= 0.5 and facing.start[2] == 0.0
        for family in ("facing", "clutter"):
            world = hw.draw(family, model, 1)
            assert 0.01 <= hw.clearance(world.obstacles, r, *world.target) <= 0.2
        clutter = hw.draw("clutter", model, 2)
        assert 40 <= len(clutter.obstacles) <= 80
        assert np.all((clutter.obstacles[:, 2] >= 0.3) & (clutter.obstacles[:, 2] <= 2.0))
        hairpin = hw.draw("hairpin", model, 3)
        assert 2 <= len(hairpin.gaps) <= 4
        assert all(-0.05 <= g <= 0.6 for g in hairpin.gaps)
    again = hw.draw("gap", "car", 4)
    assert again.obstacles.tolist() == hw.draw("gap", "car", 4).obstacles.tolist()


def test_motion_clearance_is_the_exact_distance_of_the_arc_and_the_segment() -> None:
    rng = np.random.default_rng(3)
    obstacles = np.column_stack([rng.uniform(-3, 3, (20, 2)), rng.uniform(0.1, 0.5, 20)])
    for turn in (0.0, 0.3, -1.2):
        # An arc of the car's centre under constant v, w (41): its velocity turns with theta.
        v, w, eta, theta0, dt = 1.3, turn, 4.0, 0.4, 1.0
        t = np.linspace(0.0, dt, 20001)
        speed_angle = math.atan2(0.5 * eta * w, v)
        if w == 0.0:
            xs = -1.0 + v * t * math.cos(theta0)
            ys = 0.2 + v * t * math.sin(theta0)
        else:
            k = math.hypot(v, 0.5 * eta * w) / w
            a = theta0 + speed_angle
            xs = -1.0 + k * (np.sin(a + w * t) - math.sin(a))
            ys = 0.2 - k * (np.cos(a + w * t) - math.cos(a))
        dense = np.min(np.hypot(xs[:, None] - obstacles[:, 0], ys[:, None] - obstacles[:, 1])
                       - obstacles[:, 2] - 0.25)
        got = hw.motion_clearance(obstacles, 0.25, np.array([xs[0], xs[-1]]),
                                  np.array([ys[0], ys[-1]]),
                                  np.array([theta0, theta0 + w * dt]))
        assert got[0] == pytest.approx(dense, abs=1e-6)


def _run(world: hw.HardWorld, mode: str) -> tuple[str, float]:
    """(status, least clearance over the motion between rows) of one world in one mode."""
    overrides = {"integration.delay_steps": 1} if mode == "late" else {}
    try:
        scenario = parse_scenario(world.mapping("sampled" if mode == "late" else mode),
                                  overrides)
    except UnreachableError:
        return "unreachable", math.inf
    run = scenario.run()
    clear = hw.motion_clearance(world.obstacles, world.radius, run["x"], run["y"],
                                run["theta"])
    return run.status, float(clear.min())


@pytest.mark.parametrize("model", hw.MODELS)
@pytest.mark.parametrize("family", hw.FAMILIES)
def test_hard_worlds_reached_without_collision_or_refused_before_moving(
        family: str, model: str) -> None:
    for i in range(PER_FAMILY):
        world = hw.draw(family, model, i)
        for mode in ("safe", "sampled", "late"):
            status, clearance = _run(world, mode)
            where = f"{world.name} {mode}"
            if world.verdict == hw.UNTRAVERSABLE:
                assert status == "unreachable", where
                continue
            assert status != "collision" and clearance > 0.0, (where, status, clearance)
            if mode != "late":  # one step late: 0 collisions is the acceptance
                assert status == "reached", (where, status)
