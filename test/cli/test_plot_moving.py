# SPDX-License-Identifier: Apache-2.0
"""`lbcs plot` draws the moving obstacles' tracks (issue 20)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SCENARIOS
from matplotlib.lines import Line2D

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.io.files import read_yaml
from lbcs_ros.scenario import parse_scenario
from lbcs_ros.viz.plot import render
from lbcs_ros.viz.style import MOVING_COLOR
from lbcs_ros.viz.world import world_of

pytestmark = pytest.mark.ros_free


def test_each_moving_obstacle_has_its_track_over_the_run() -> None:
    base = read_yaml(SCENARIOS / "example_8_2.yaml", ScenarioError)
    moving = [{"radius": 0.8, "position": [20.0, 5.0], "velocity": [-0.4, 0.4]},
              {"radius": 0.5, "waypoints": [[10.0, 10.0], [15.0, 10.0]], "speed": 0.5}]
    run = parse_scenario({**base, "moving_obstacles": moving}).run(t_final=4.0)
    world = world_of(run)
    assert len(world.moving_tracks) == 2 and world.moving_radii == (0.8, 0.5)
    t = run["t"]
    assert np.allclose(world.moving_tracks[0], np.c_[20.0 - 0.4 * t, 5.0 + 0.4 * t])
    figure = render(run, ["trajectory"])
    tracks = [line for ax in figure.axes for line in ax.get_lines()
              if isinstance(line, Line2D) and line.get_color() == MOVING_COLOR
              and len(line.get_xdata()) == len(t)]
    assert len(tracks) == 2
    plain = parse_scenario(base).run(t_final=0.5)
    assert world_of(plain).moving_tracks == ()
