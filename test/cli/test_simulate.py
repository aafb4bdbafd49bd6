# SPDX-License-Identifier: Apache-2.0
"""`lbcs simulate`: exit codes, printed record and summary, the CSV."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from lbcs_ros.cli.main import main
from lbcs_ros.core.record import COLUMNS, WORLD_PREFIX

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"


def test_reached_exit_0_prints_record_and_summary(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run.csv"
    assert main(["simulate", str(SCENARIOS / "example_9_2.yaml"), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "S|1 = {0.0, " in text and "I(S|6) = {[" in text
    for label in ("reached the target", "final distance", "path length", "closest approach",
                  "switches", "max steering"):
        assert label in text
    lines = out.read_text().splitlines()
    assert lines[0].startswith(WORLD_PREFIX)
    world = json.loads(lines[0][len(WORLD_PREFIX):])
    assert world["model"] == "car" and len(world["landmarks"]) == 5
    rows = list(csv.DictReader(lines[1:]))
    assert tuple(rows[0]) == COLUMNS
    assert float(rows[0]["t"]) == 0.0 and rows[0]["subsystem"] == "1"
    assert {r["landmark"] for r in rows} == {"0", "1", "2", "3", "4", "5"}  # 5 = the target
    assert all(abs(float(r["v"])) <= 1.0 for r in rows)


def test_not_reached_exit_1(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", str(SCENARIOS / "example_9_4.yaml"), "--t-final", "5"]) == 1
    assert "did not reach the target" in capsys.readouterr().out


def test_collision_exit_1(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", str(SCENARIOS / "example_7_2.yaml"), "--mode", "paper"]) == 1
    text = capsys.readouterr().out
    assert "collided" in text and "collision        obstacles[" in text


def test_bad_command_line_values_are_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", str(SCENARIOS / "example_9_2.yaml"), "--dt", "-0.1"]) == 2
    assert "integration.dt: must be > 0" in capsys.readouterr().err


def test_unwritable_csv_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "no" / "such" / "dir" / "run.csv"
    assert main(["simulate", str(SCENARIOS / "example_9_2.yaml"), "--out", str(target)]) == 2
    assert "--out" in capsys.readouterr().err


def test_csv_round_trip(tmp_path: Path) -> None:
    from lbcs_ros.scenario import load_scenario
    from lbcs_ros.viz.loading import read_csv

    run = load_scenario(SCENARIOS / "example_9_4.yaml").run(t_final=10.0)
    path = tmp_path / "run.csv"
    path.write_text(run.csv_text())
    back = read_csv(path)
    for name in COLUMNS:
        assert np.array_equal(back[name], run[name], equal_nan=True), name
    assert back.world == run.world and back.status == run.status and back.dt == run.dt


def test_a_csv_of_before_the_guard_columns_still_loads(tmp_path: Path) -> None:
    from lbcs_ros.core.record import LEGACY_COLUMNS
    from lbcs_ros.scenario import load_scenario
    from lbcs_ros.viz.loading import read_csv

    run = load_scenario(SCENARIOS / "example_9_4.yaml").run(mode="sampled", t_final=10.0)
    lines = run.csv_text().splitlines(keepends=True)
    old = [lines[0], *(",".join(r.rstrip("\n").split(",")[:len(LEGACY_COLUMNS)]) + "\n"
                       for r in lines[1:])]
    path = tmp_path / "old.csv"
    path.write_text("".join(old))
    back = read_csv(path)
    assert np.array_equal(back["x"], run["x"])
    assert np.isnan(back["held_clearance"]).all() and np.isnan(back["guard_scale"]).all()


@pytest.mark.parametrize("content", ["", "a,b,c\n1,2,3\n", "t,x\n"])
def test_read_csv_rejects_other_files(tmp_path: Path, content: str) -> None:
    from lbcs_ros.viz.loading import read_csv

    path = tmp_path / "other.csv"
    path.write_text(content)
    with pytest.raises(ValueError, match=str(path)):
        read_csv(path)


def test_simulate_with_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    figure = tmp_path / "run.png"
    assert main(["simulate", str(SCENARIOS / "example_9_2.yaml"), "--plot", str(figure)]) == 0
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"figure           {figure}" in capsys.readouterr().out
    assert main(["simulate", str(SCENARIOS / "example_9_2.yaml"), "--plot",
                 str(tmp_path / "run.bmp")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lbcs simulate: --plot ")
