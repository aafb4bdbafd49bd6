# SPDX-License-Identifier: Apache-2.0
"""The scenario's `map:` key: the map's disks join the obstacles; simulate and plot run it."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from map_worlds import ROOM, ROOM_SCENARIO

from lbcs_ros.cli.main import main
from lbcs_ros.core.errors import ScenarioError, UnreachableError
from lbcs_ros.maps import cover_disks, read_map
from lbcs_ros.scenario import load_scenario

DATA = ROOM.parent
SCENARIO = ROOM_SCENARIO


def _write(folder: Path, **changes: Any) -> Path:
    (folder / "maps").mkdir(exist_ok=True)
    for name in ("room.yaml", "room.pgm"):
        shutil.copy(DATA / name, folder / "maps" / name)
    data = {**SCENARIO, **changes}
    path = folder / "room_scenario.yaml"
    path.write_text(yaml.safe_dump({k: v for k, v in data.items() if v is not None}))
    return path


def test_map_disks_join_the_listed_obstacles(tmp_path: Path) -> None:
    scenario = load_scenario(_write(tmp_path))
    disks = cover_disks(read_map(DATA / "room.yaml")).disks
    assert len(scenario.obstacles) == 1 + len(disks)
    assert np.allclose(scenario.obstacles[0], [0.5, -0.2, 0.05])
    assert np.allclose(scenario.obstacles[1:], disks)
    world = scenario.world()
    assert world["map"]["file"] == str((tmp_path / "maps" / "room.yaml").resolve())
    assert scenario.landmark_plan is not None and not scenario.landmark_plan.violations


def test_a_goal_in_the_closed_closet_is_unreachable_before_moving(tmp_path: Path) -> None:
    with pytest.raises(UnreachableError, match="unreachable: the target is enclosed"):
        load_scenario(_write(tmp_path, target={"position": [3.3, 2.0], "radius": 0.1}))


@pytest.mark.parametrize(("changes", "message"), [
    ({"map": {"fle": "maps/room.yaml"}}, "map.fle: unknown key"),
    ({"map": {}}, "map.file: missing"),
    ({"map": "maps/room.yaml"}, "map: must be a mapping, got str"),
    ({"map": {"file": "maps/none.yaml"}}, "map.file: "),
    ({"map": {"file": "maps/room.yaml", "unknown_is_occupied": "yes"}},
     "map.unknown_is_occupied: must be true or false"),
    ({"map": {"file": "maps/room.yaml", "excess": 0.001}},
     "map.excess: must be >= 0.0103553, got 0.001"),
    ({"gains": {**SCENARIO["gains"], "beta": [1e-6]}}, "gains.beta: must be one number"),
    ({"start": [1.7, 0.5, 0.0]}, "start: inside obstacles"),  # 0.1 m from the divider
])
def test_bad_map_keys_are_one_line(tmp_path: Path, changes: dict[str, Any],
                                   message: str) -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, **changes))
    assert message in str(info.value) and "\n" not in str(info.value)


def test_simulate_and_plot_a_map_scenario(tmp_path: Path) -> None:
    out, figure = tmp_path / "run.csv", tmp_path / "run.png"
    assert main(["simulate", str(_write(tmp_path)), "--out", str(out), "--quiet"]) == 0
    assert main(["plot", str(out), "--out", str(figure)]) == 0
    assert figure.stat().st_size > 10_000


def test_by_file_the_mapping_keeps_the_map_apart_from_the_listed_obstacles(
        tmp_path: Path) -> None:
    """lbcs/scenario carries it so: a replay tells the map's disks from the listed ones, as
    the nodes do (a plan's own map disks replace the scenario's)."""
    from lbcs_ros.runtime.goals import with_obstacles
    from lbcs_ros.scenario import parse_scenario

    scenario = load_scenario(_write(tmp_path))
    mapping = scenario.to_mapping(map_by_file=True)
    assert len(mapping["obstacles"]) == 1 and mapping["map"]["file"] == scenario.world_map.file
    again = parse_scenario(mapping, source="<recorded>")
    np.testing.assert_array_equal(again.obstacles, scenario.obstacles)
    assert again.gains.beta == scenario.gains.beta
    disks = scenario.world_map.disks()
    np.testing.assert_array_equal(with_obstacles(again, disks).obstacles,
                                  with_obstacles(scenario, disks).obstacles)
    inline = parse_scenario(scenario.to_mapping(), source="<recorded>")  # the map inlined
    assert len(with_obstacles(inline, disks).obstacles) == len(scenario.obstacles) + len(disks)
