# SPDX-License-Identifier: Apache-2.0
"""Random worlds of a sweep: per-world seeds and the scenario mapping of world i.

World i of a sweep with ``worlds.seed: s`` draws its landmarks, obstacles, initial heading
and (on a map) start and goal from four seeds of
``numpy.random.SeedSequence(s, spawn_key=(i,))``. The seeds
depend on (s, i) only, not on the world count, the gain sets or the order the runs are
executed in, so world 17 is the same world in a 20-world and a 1,000-world sweep.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lbcs_ros.scenario.moving import crossing_obstacles
from lbcs_ros.scenario.parse import apply_overrides
from lbcs_ros.scenario.world_map import free_start_goal

RANDOM_SECTIONS = ("landmarks", "obstacles")
# Scenario gain names; a gain-set key without a dot means gains.<key>.
GAIN_NAMES = ("mu", "varphi", "alpha", "gamma", "beta", "lambda", "epsilon")


@dataclass(frozen=True)
class WorldSeeds:
    """The seeds of one world (32-bit, as `numpy.random.default_rng` takes them)."""

    landmarks: int
    obstacles: int
    heading: int
    start_goal: int = 0
    moving: int = 0


def world_seeds(seed: int, index: int) -> WorldSeeds:
    """Seeds of world `index` of a sweep seeded `seed`: independent streams per world."""
    # The fourth and fifth words came later: generate_state's first words stay the same.
    a, b, c, d, e = np.random.SeedSequence(seed, spawn_key=(index,)).generate_state(5)
    return WorldSeeds(int(a), int(b), int(c), int(d), int(e))


def random_section(base: Mapping[str, Any], kind: str) -> dict[str, Any] | None:
    """The ``random:`` mapping of the base's landmarks or obstacles, or None if listed."""
    section = base.get(kind)
    if isinstance(section, dict) and isinstance(section.get("random"), dict):
        return dict(section["random"])
    return None


def world_mapping(base: Mapping[str, Any], vary: Mapping[str, Any],
                  seeds: WorldSeeds) -> tuple[dict[str, Any], float | None]:
    """The scenario mapping of one world and its initial heading (None: the base's).

    Each random section of the base (merged with its `vary` entry) is re-seeded from
    `seeds`; a `vary` entry for a section the base lists explicitly replaces the list.
    """
    out = copy.deepcopy(dict(base))
    for kind in RANDOM_SECTIONS:
        section = random_section(base, kind)
        if kind in vary:
            section = {**(section or {}), **vary[kind]}
        if section is not None:
            section["seed"] = getattr(seeds, kind)
            out[kind] = {"random": section}
    if "start_goal" in vary:
        start, goal = free_start_goal(out, seeds.start_goal, **vary["start_goal"])
        old = out.get("start")
        theta = old[2] if isinstance(old, list) and len(old) == 3 else 0.0
        out["start"] = [start[0], start[1], theta]
        target = out.get("target")
        out["target"] = {**(target if isinstance(target, dict) else {}), "position": goal}
    if "moving_obstacles" in vary:  # issue 20: disks crossing the way, after the listed ones
        m = vary["moving_obstacles"]
        start, target = out["start"], out["target"]["position"]
        listed = out.get("moving_obstacles") or []
        out["moving_obstacles"] = [*listed, *crossing_obstacles(
            (start[0], start[1]), (target[0], target[1]), m["count"], m["speed"], m["radius"],
            m["robot_speed"], float(out.get("robot_radius", 0.0)), seeds.moving)]
    heading: float | None = None
    if "start_heading" in vary:
        lo, hi = vary["start_heading"]
        heading = float(np.random.default_rng(seeds.heading).uniform(lo, hi)) if hi > lo else lo
        start = out.get("start")
        if isinstance(start, list) and len(start) == 3:
            out["start"] = [start[0], start[1], heading]
        # A malformed start is left as it is for the scenario validator to name.
    else:
        start = out.get("start")
        if isinstance(start, list) and len(start) == 3 and isinstance(start[2], int | float):
            heading = float(start[2])
    return out, heading


def scenario_key(gain_key: str) -> str:
    """The dotted scenario key a gain-set key sets (``lambda`` -> ``gains.lambda``)."""
    return gain_key if "." in gain_key else f"gains.{gain_key}"


def with_gains(mapping: Mapping[str, Any], gain_set: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of a world's mapping with one gain set applied."""
    return apply_overrides(dict(mapping), {scenario_key(k): v for k, v in gain_set.items()})
