# SPDX-License-Identifier: Apache-2.0
"""A sweep on a map: random start and goal pairs in free space (vary.start_goal)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from map_worlds import ROOM, ROOM_SCENARIO

from lbcs_ros.maps import Reach, cell_clearance, read_map
from lbcs_ros.scenario import parse_scenario
from lbcs_ros.sweep.errors import SweepError
from lbcs_ros.sweep.spec import load_spec


def _spec(folder: Path, vary: object) -> Path:
    (folder / "scenarios" / "maps").mkdir(parents=True)
    for name in ("room.yaml", "room.pgm"):
        shutil.copy(ROOM.parent / name, folder / "scenarios" / "maps" / name)
    (folder / "scenarios" / "room.yaml").write_text(yaml.safe_dump(ROOM_SCENARIO))
    spec = {"base": "scenarios/room.yaml", "worlds": {"count": 6, "seed": 4}, "vary": vary,
            "planning": {"replan": 1}}
    (folder / "sweeps").mkdir()
    path = folder / "sweeps" / "room.yaml"
    path.write_text(yaml.safe_dump(spec).replace("scenarios/", "../scenarios/"))
    return path


def test_start_and_goal_are_drawn_in_free_space(tmp_path: Path) -> None:
    spec = load_spec(_spec(tmp_path, {"start_goal": {"min_distance": 1.5},
                                      "start_heading": [-1.0, 1.0]}))
    grid = read_map(ROOM)
    reach = Reach.of(grid, 0.2)
    starts, goals = [], []
    for i in range(spec.world_count):
        mapping, task = spec.world(i)
        start, goal = mapping["start"], mapping["target"]["position"]
        assert -1.0 <= start[2] == task.start_heading <= 1.0
        assert np.hypot(start[0] - goal[0], start[1] - goal[1]) >= 1.5
        for point in (start[:2], goal):
            clear, _ = cell_clearance(grid, np.array([point, point]), 1.0)
            assert clear >= 0.2 + 0.05
        starts.append(start[:2])
        goals.append(goal)
        if reach.connected(np.array([start[:2]]), np.array([goal]))[0]:
            assert parse_scenario(mapping, source=task.source).landmark_plan is not None
    assert len({tuple(s) for s in starts}) == spec.world_count  # a new pair per world
    again = load_spec(_spec(tmp_path / "again", {"start_goal": {"min_distance": 1.5},
                                                 "start_heading": [-1.0, 1.0]}))
    assert again.world(3)[0]["start"] == spec.world(3)[0]["start"]  # seeded


@pytest.mark.parametrize(("vary", "message"), [
    ({"start_goal": {"distance": 1.0}}, "vary.start_goal.distance: unknown key"),
    ({"start_goal": {"min_distance": -1}}, "vary.start_goal.min_distance: must be a number"),
])
def test_bad_start_goal(tmp_path: Path, vary: object, message: str) -> None:
    with pytest.raises(SweepError, match=message):
        load_spec(_spec(tmp_path, vary))
