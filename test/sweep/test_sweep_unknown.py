# SPDX-License-Identifier: Apache-2.0
"""A sweep's `vary.unknown_fraction`: that share of each world's obstacles found only by
the simulated scan; the rows run closed-loop with it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from lbcs_ros.scenario import parse_scenario
from lbcs_ros.sweep import load_spec
from lbcs_ros.sweep.chunk import run_task
from lbcs_ros.sweep.errors import SweepError

pytestmark = pytest.mark.ros_free

SWEEPS = Path(__file__).resolve().parents[2] / "config" / "sweeps"


def spec_file(tmp_path: Path, **vary: Any) -> Path:
    data = yaml.safe_load((SWEEPS / "planned_9_4.yaml").read_text())
    data["base"] = str(SWEEPS.parent / "scenarios" / "example_9_4.yaml")
    data["vary"].update(vary)
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_half_the_disks_are_unknown_and_the_row_runs_with_the_scan(tmp_path: Path) -> None:
    spec = load_spec(spec_file(tmp_path, unknown_fraction=0.5))
    plain = load_spec(SWEEPS / "planned_9_4.yaml")
    task = spec.task(1, 0)
    scenario = parse_scenario(task.scenario)
    assert scenario.lidar is not None
    assert (len(scenario.obstacles), len(scenario.unknown_obstacles)) == (8, 7)
    every = parse_scenario({**plain.task(1, 0).scenario, "planning": {"enabled": False},
                            "rule": "detection"}).obstacles
    hidden = {tuple(d) for d in scenario.unknown_obstacles.tolist()}
    assert hidden <= {tuple(d) for d in every.tolist()}  # the world's own disks, moved
    assert spec.task(1, 0).scenario == task.scenario  # seeded: the same each time
    assert spec.spec_hash != plain.spec_hash
    row = run_task(task)
    assert row["status"] == "reached" and row["replans"] >= 1


@pytest.mark.parametrize("value", [-0.1, 1.5, "half"])
def test_a_bad_fraction_is_one_line(tmp_path: Path, value: Any) -> None:
    with pytest.raises(SweepError, match=r"^vary\.unknown_fraction: must be a number in"):
        load_spec(spec_file(tmp_path, unknown_fraction=value))
