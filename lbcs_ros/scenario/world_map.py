# SPDX-License-Identifier: Apache-2.0
"""The scenario's `map:` section: a map_server map whose blocked cells join the obstacles.

    map:
      file: depot.yaml            # map_server YAML, relative to the scenario file
      unknown_is_occupied: true   # unknown cells (-1) block like occupied ones (default)
      excess: 0.05                # m the disks may reach beyond the cells (default one cell)

The map's cells are covered by disks (`lbcs_ros.maps.cover`): every blocked cell lies in
their union and no point of them is more than `excess` from a blocked cell. The disks are
appended to the scenario's own obstacles (listed or random ones come first), so with a map
`gains.beta` is one number for all of them.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.core.vehicles import protective_radius
from lbcs_ros.io.checks import Checks
from lbcs_ros.maps.cover import EXCESS_CELLS, MIN_EXCESS_CELLS, cover_disks
from lbcs_ros.maps.grid import OccupancyMap, read_map
from lbcs_ros.maps.reach import Reach, draw_pairs

KEYS = ("file", "unknown_is_occupied", "excess")
_CHECKS = Checks(ScenarioError)


@dataclass(frozen=True)
class MapSettings:
    """A scenario's map: the YAML's absolute path, the unknown-cell switch, the bound."""

    file: str
    unknown_is_occupied: bool = True
    excess: float | None = None  # m; None: EXCESS_CELLS cells

    def grid(self) -> OccupancyMap:
        return _grid(self.file, _mtime(self.file))

    def disks(self) -> FloatArray:
        """(q, 3) disks covering the blocked cells (cached per file, switch and bound)."""
        return _disks(self.file, _mtime(self.file), self.unknown_is_occupied, self.excess)

    def bound(self) -> float:
        """The over-approximation bound in metres (`excess` or its default)."""
        return EXCESS_CELLS * self.grid().resolution if self.excess is None else self.excess

    def to_mapping(self) -> dict[str, Any]:
        out: dict[str, Any] = {"file": self.file, "unknown_is_occupied": self.unknown_is_occupied}
        if self.excess is not None:
            out["excess"] = self.excess
        return out


def parse_map(section: Any, source: str) -> MapSettings:
    """The `map:` section of a scenario read from `source` (a path, or "<scenario>")."""
    section = _CHECKS.mapping(section, "map")
    _CHECKS.keys(section, KEYS, "map")
    name = _CHECKS.require(section, "file", "map")
    if not isinstance(name, str) or not name:
        raise ScenarioError("map.file", f"must be a map_server YAML's name, got {name!r}")
    folder = Path(source).parent if not source.startswith("<") else Path.cwd()
    path = Path(name) if os.path.isabs(name) else folder / name
    unknown = section.get("unknown_is_occupied", True)
    if not isinstance(unknown, bool):
        raise ScenarioError("map.unknown_is_occupied", f"must be true or false, got {unknown!r}")
    excess = section.get("excess")
    settings = MapSettings(str(path.resolve()), unknown, None if excess is None else
                           _CHECKS.number(excess, "map.excess"))
    if settings.excess is not None:  # a lone cell's disk reaches (sqrt 2 - 1) / 2 cells out
        _CHECKS.number(settings.excess, "map.excess",
                       lo=MIN_EXCESS_CELLS * settings.grid().resolution)
    else:
        settings.grid()  # the file's problems now, naming map.file
    return settings


def _mtime(path: str) -> int:
    try:
        return os.stat(path).st_mtime_ns
    except OSError:
        return 0  # read_map names the problem


def _error(where: str, reason: str) -> ScenarioError:
    return ScenarioError("map.file", f"{where}: {reason}")


@functools.lru_cache(maxsize=8)
def _grid(path: str, mtime: int) -> OccupancyMap:
    return read_map(path, _error)


@functools.lru_cache(maxsize=8)
def _disks(path: str, mtime: int, unknown: bool, excess: float | None) -> FloatArray:
    disks = cover_disks(_grid(path, mtime), unknown, excess).disks
    disks.flags.writeable = False
    return disks


def join_obstacles(obstacles: FloatArray, settings: MapSettings | None) -> FloatArray:
    """The scenario's obstacles followed by the map's disks."""
    if settings is None:
        return obstacles
    return np.vstack((obstacles.reshape(-1, 3), settings.disks()))


def with_map_beside(mapping: dict[str, Any], folder: Path) -> dict[str, Any]:
    """A scenario mapping whose relative `map.file` is made absolute against `folder` (a
    sweep's base file's), so that its worlds read the map wherever they run."""
    section = mapping.get("map")
    if not isinstance(section, dict) or not isinstance(section.get("file"), str):
        return mapping  # absent, or malformed for parse_map to name
    name = section["file"]
    if os.path.isabs(name):
        return mapping
    return {**mapping, "map": {**section, "file": str((folder / name).resolve())}}


def free_start_goal(mapping: dict[str, Any], seed: int, min_distance: float = 1.0
                    ) -> tuple[list[float], list[float]]:
    """A random start and goal for a scenario on a map (a sweep's `vary.start_goal`): cell
    centres at least r + excess + 1 mm from every blocked cell, `min_distance` apart (r: the
    scenario's robot_radius or the car's protective radius), drawn from `seed`."""
    settings = parse_map(mapping.get("map"), "<sweep>")
    radius = _radius(mapping)
    reach = _reach(settings.file, _mtime(settings.file), settings.unknown_is_occupied, radius)
    starts, goals = draw_pairs(reach, 1, radius + settings.bound() + 1e-3,
                               np.random.default_rng(seed), min_distance)
    return [float(v) for v in starts[0]], [float(v) for v in goals[0]]


def _radius(mapping: dict[str, Any]) -> float:
    value = mapping.get("robot_radius")
    car = mapping.get("car")
    if value is None and isinstance(car, dict):
        clearance = car.get("clearance", 0.0)
        eps = clearance if isinstance(clearance, list | tuple) else [clearance] * 2
        try:
            return protective_radius(float(car["eta"]), float(car["l"]), float(eps[0]),
                                     float(eps[1]))
        except (KeyError, TypeError, ValueError, IndexError):
            pass
    if isinstance(value, int | float) and not isinstance(value, bool) and value > 0:
        return float(value)
    raise ScenarioError("robot_radius", "needed (a number > 0, or the car's keys) to draw a "
                        "start and goal on the map")


@functools.lru_cache(maxsize=8)
def _reach(path: str, mtime: int, unknown: bool, radius: float) -> Reach:
    return Reach.of(_grid(path, mtime), radius, unknown_is_occupied=unknown)
