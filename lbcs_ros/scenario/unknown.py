# SPDX-License-Identifier: Apache-2.0
"""A share of a world's obstacles made unknown: found only through the simulated scan."""

from __future__ import annotations

from typing import Any

import numpy as np

from lbcs_ros.scenario.parse import parse_scenario

# The lidar of issue 19's acceptance: 360 beams to 12 m (the rest as `LidarSettings`).
ACCEPTANCE_LIDAR = {"beams": 360, "range_max": 12.0}


def with_unknown_obstacles(mapping: dict[str, Any], fraction: float, seed: int,
                           lidar: dict[str, Any] | None = None) -> dict[str, Any]:
    """`mapping` with floor(fraction * q) of its q obstacles (drawn with `seed`) moved to
    `unknown_obstacles`, its random landmarks and obstacles resolved, and a `lidar` section
    (`lidar`, else the file's, else ACCEPTANCE_LIDAR). A planned scenario plans among the
    obstacles left known when it is parsed."""
    planning = mapping.get("planning") if isinstance(mapping.get("planning"), dict) else {}
    drawn = parse_scenario({**mapping, "planning": {**planning, "enabled": False}}
                           if planning else mapping)
    if drawn.world_map is not None:  # the map's disks are the map's: only listed ones hide
        disks = drawn.obstacles[:len(drawn.obstacles) - len(drawn.world_map.disks())]
    else:
        disks = drawn.obstacles
    hidden = np.zeros(len(disks), dtype=bool)
    hidden[np.random.default_rng(seed).choice(len(disks), int(fraction * len(disks)),
                                              replace=False)] = True
    out = dict(mapping)
    out.update(obstacles=disks[~hidden].tolist(), unknown_obstacles=disks[hidden].tolist(),
               lidar=dict(lidar if lidar is not None else
                          mapping.get("lidar", ACCEPTANCE_LIDAR)))
    out["landmarks"] = drawn.landmarks.tolist()  # drawn as among all the obstacles
    beta = out.get("gains", {}).get("beta")
    if isinstance(beta, list):  # one per listed obstacle: keep the known ones'
        out["gains"] = {**out["gains"], "beta": [b for b, h in zip(beta, hidden, strict=False)
                                                 if not h]}
    return out
