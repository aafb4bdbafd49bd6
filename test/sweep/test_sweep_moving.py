# SPDX-License-Identifier: Apache-2.0
"""Sweeps with moving obstacles (issue 20): `vary.moving_obstacles`, the rows' collision
kinds, and a seeded sample of the acceptance sweep (bench/moving_obstacles.py)."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import pytest

from lbcs_ros.io.files import read_yaml
from lbcs_ros.scenario import parse_scenario
from lbcs_ros.sweep import parse_spec
from lbcs_ros.sweep.chunk import MOVING_COLUMNS, run_task
from lbcs_ros.sweep.errors import SweepError

pytestmark = pytest.mark.ros_free

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))
from moving_obstacles import MOVING, spec_of  # noqa: E402

SWEEPS = ROOT / "config" / "sweeps"


def spec_with(moving: Any) -> Any:
    data = read_yaml(SWEEPS / "paper_8_2.yaml", SweepError)
    data["worlds"]["count"] = 3
    data["vary"]["moving_obstacles"] = moving
    return parse_spec(data, SWEEPS)


@pytest.mark.parametrize(("moving", "key", "reason"), [
    ({**MOVING, "count": -1}, "vary.moving_obstacles.count", ""),
    ({**MOVING, "speed": [0.5, 0.1]}, "vary.moving_obstacles.speed", "lo <= hi"),
    ({**MOVING, "radius": 0.0}, "vary.moving_obstacles.radius", "0 < lo"),
    ({**MOVING, "robot_speed": 0}, "vary.moving_obstacles.robot_speed", "> 0"),
    ({**MOVING, "seed": 1}, "vary.moving_obstacles.seed", "unknown key"),
    ({k: v for k, v in MOVING.items() if k != "count"}, "vary.moving_obstacles", "count"),
])
def test_bad_moving_sections_name_the_field(moving: Any, key: str, reason: str) -> None:
    with pytest.raises(SweepError) as err:
        spec_with(moving)
    assert str(err.value).startswith(key) and reason in str(err.value)


def test_the_disks_cross_the_way_and_are_the_same_for_a_world_in_any_sweep() -> None:
    spec = spec_with(dict(MOVING))
    assert spec.moving and set(MOVING_COLUMNS) <= set(spec.columns)
    mapping, _ = spec.world(2)
    again, _ = spec_with({**MOVING}).world(2)
    assert mapping["moving_obstacles"] == again["moving_obstacles"]
    scenario = parse_scenario(mapping)
    (sx, sy, _), (tx, ty) = scenario.start, scenario.target
    assert len(scenario.moving_obstacles) == 5
    for o in scenario.moving_obstacles:
        assert 0.0 <= o.top_speed <= MOVING["speed"][1] and 0.5 <= o.radius <= 1.0
        # it crosses the way: the line o(0) + v t meets the segment start-target
        (px, py), (vx, vy) = o.position, o.velocity
        ex, ey = tx - sx, ty - sy
        det = vx * ey - vy * ex
        t = ((sx - px) * ey - (sy - py) * ex) / det
        u = ((sx - px) * vy - (sy - py) * vx) / det
        assert t > 0.0 and 0.2 - 1e-9 <= u <= 0.9 + 1e-9
    plain = parse_spec(read_yaml(SWEEPS / "paper_8_2.yaml", SweepError), SWEEPS)
    assert not plain.moving and not set(MOVING_COLUMNS) & set(plain.columns)
    assert plain.world(2)[0]["obstacles"] == mapping["obstacles"]  # the same still world


def test_a_seeded_sample_of_the_acceptance_sweep() -> None:
    """Five of the acceptance's 1,000 worlds (escape on, safe mode, obstacles known
    exactly): no collision of the robot's, and the robot reaches the target."""
    spec = spec_of("escape_8_2", True, 5)
    rows = [run_task(spec.task(i, 0)) for i in range(5)]
    assert [r["collisions_robot"] for r in rows] == [0] * 5
    assert sum(r["status"] == "reached" for r in rows) >= 4
    assert all(math.isfinite(r["closest_approach"]) and r["closest_approach"] > 0.0
               for r in rows)
