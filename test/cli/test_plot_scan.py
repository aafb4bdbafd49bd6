# SPDX-License-Identifier: Apache-2.0
"""`lbcs plot` of a run with the simulated scan: the last scan's returns and the unknown
obstacles, drawn apart from the known ones; from the run and from its CSV."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.patches import Circle

from lbcs_ros.runtime.scanned_run import run_scanned
from lbcs_ros.scenario import load_scenario
from lbcs_ros.viz import render
from lbcs_ros.viz.loading import read_csv

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"
UNKNOWN = [[9.0, 2.2, 1.0]]


def test_the_last_scan_and_the_unknown_obstacles_are_drawn(tmp_path: Path) -> None:
    scenario = load_scenario(SCENARIOS / "example_9_4.yaml", {
        "planning.enabled": True, "car.steering": "feasible", "lidar": {},
        "unknown_obstacles": UNKNOWN})
    run = run_scanned(scenario, t_final=3.0)
    path = tmp_path / "scan.csv"
    with path.open("w", encoding="utf-8") as out:
        run.to_csv(out)
    for each in (run, read_csv(path)):
        fig = render(each, ["trajectory"], size=(6.0, 5.0), dpi=50)
        (points,) = [ln for ax in fig.get_axes() for ln in ax.get_lines()
                     if ln.get_gid() == "scan"]
        last = np.asarray(each.world["scan"]["last_scan"])
        assert len(last) > 0
        np.testing.assert_array_equal(points.get_xdata(), last[:, 0])
        (disk,) = [p for ax in fig.get_axes() for p in ax.patches
                   if p.get_gid() == "unknown obstacle"]
        assert isinstance(disk, Circle) and disk.center == (9.0, 2.2) and disk.get_hatch()


def test_a_run_without_a_scan_draws_neither() -> None:
    run = load_scenario(SCENARIOS / "example_9_4.yaml").run(t_final=1.0)
    fig = render(run, ["trajectory"], size=(6.0, 5.0), dpi=50)
    assert not [ln for ax in fig.get_axes() for ln in ax.get_lines() if ln.get_gid() == "scan"]
    assert not [p for ax in fig.get_axes() for p in ax.patches
                if p.get_gid() == "unknown obstacle"]
