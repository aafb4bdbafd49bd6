# SPDX-License-Identifier: Apache-2.0
"""Random worlds: landmarks and obstacles drawn from the seed a scenario file gives."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.scenario.schema import CHECKS, KEYS

_MAX_PLACEMENT_TRIES = 10_000


def random_disks(spec: dict[str, Any], where: str, robot_radius: float, start: list[float],
                  target: list[float], obstacles: FloatArray | None,
                  positive_radius: bool) -> FloatArray:
    """Draw disks from `spec`'s seed.

    Obstacles keep `min_gap` (default: the robot's diameter) clear of the start, the target
    and each other; landmarks lie outside every obstacle's reach r_o + r_a, by `min_gap`
    (default 0), so each one can be reached.
    """
    CHECKS.keys(spec, KEYS["random"], where)
    count = CHECKS.whole(CHECKS.require(spec, "count", where), f"{where}.count", 0)
    seed = CHECKS.whole(CHECKS.require(spec, "seed", where), f"{where}.seed", 0)
    xmin, xmax, ymin, ymax = CHECKS.numbers(CHECKS.require(spec, "area", where), f"{where}.area", 4)
    if not (xmin < xmax and ymin < ymax):
        raise ScenarioError(f"{where}.area", "must be [xmin, xmax, ymin, ymax] with min < max")
    radius = spec.get("radius", 0.5)
    if isinstance(radius, list | tuple):
        rmin, rmax = CHECKS.numbers(radius, f"{where}.radius", 2)
    else:
        rmin = rmax = CHECKS.number(radius, f"{where}.radius")
    if rmin > rmax or rmin < 0.0 or (positive_radius and rmin == 0.0):
        raise ScenarioError(f"{where}.radius", "must be > 0 (or [min, max] with 0 < min <= max)")
    default_gap = 2.0 * robot_radius if obstacles is None else 0.0
    gap = CHECKS.number(spec.get("min_gap", default_gap), f"{where}.min_gap", lo=0.0)
    rng = np.random.default_rng(seed)
    placed: list[tuple[float, float, float]] = []
    # As floats, (x, y, r_o + r_a + gap): a sweep tests thousands of draws a second.
    avoid = [(float(o[0]), float(o[1]), o[2] + robot_radius + gap)
             for o in (obstacles if obstacles is not None else ())]
    for _ in range(_MAX_PLACEMENT_TRIES):
        if len(placed) == count:
            break
        x = float(rng.uniform(xmin, xmax))
        y = float(rng.uniform(ymin, ymax))
        r = float(rng.uniform(rmin, rmax)) if rmax > rmin else rmin
        if obstacles is None:  # placing obstacles
            clear = r + robot_radius + gap
            if math.dist((x, y), start) <= clear or math.dist((x, y), target) <= clear:
                continue
            if any(math.dist((x, y), p[:2]) <= r + p[2] + gap for p in placed):
                continue
        elif any(math.hypot(x - ox, y - oy) <= reach for ox, oy, reach in avoid):
            continue
        placed.append((x, y, r))
    if len(placed) < count:
        raise ScenarioError(where, f"placed only {len(placed)} of {count} after "
                            f"{_MAX_PLACEMENT_TRIES} draws; enlarge the area or shrink "
                            "radius/min_gap")
    return np.asarray(placed, dtype=float).reshape(-1, 3)
