# SPDX-License-Identifier: Apache-2.0
"""Figures of runs: trajectory (Figs. 3a, 4a, 9a, 10a), detection snapshots (Figs. 6, 11),
the Lyapunov function (Figs. 3b, 4b) and velocity/heading (Figs. 9b-c, 10b-c).

    from lbcs_ros.viz import plot_run, load_run
    plot_run(load_run("run.csv"), Path("run.png"))

Needs matplotlib (imported here, so import this package lazily where it is optional).
"""

from lbcs_ros.viz.decimate import minmax_indices, path_indices
from lbcs_ros.viz.errors import PlotError
from lbcs_ros.viz.loading import load_run
from lbcs_ros.viz.plot import PANELS, default_panels, plot_run, points_drawn, render

__all__ = [
    "PANELS",
    "PlotError",
    "default_panels",
    "load_run",
    "minmax_indices",
    "path_indices",
    "plot_run",
    "points_drawn",
    "render",
]
