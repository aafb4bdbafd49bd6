# SPDX-License-Identifier: Apache-2.0
"""A small planned world for the goal tests: a disk between start and target, a ring that
encloses (10, 8), and a point mass quick enough for a lockstep run of a few hundred steps."""

from __future__ import annotations

from pathlib import Path

WORLD = """\
name: goal_world
description: Planned point mass; a disk on the way, a closed ring around (10, 8)
model: point_mass
rule: hierarchical
start: [0.0, 0.0, 0.0]
target: {position: [8.0, 0.0], radius: 0.5}
robot_radius: 0.5
landmarks: []
obstacles:
  - [4.0, 0.0, 1.0]
  - [13.5, 8.0, 1.2]
  - [12.8316, 10.0572, 1.2]
  - [11.0816, 11.3287, 1.2]
  - [8.9184, 11.3287, 1.2]
  - [7.1684, 10.0572, 1.2]
  - [6.5, 8.0, 1.2]
  - [7.1684, 5.9428, 1.2]
  - [8.9184, 4.6713, 1.2]
  - [11.0816, 4.6713, 1.2]
  - [12.8316, 5.9428, 1.2]
gains: {mu: 0.7, varphi: 0.7, alpha: 0.05, gamma: 0.05, beta: 0.005, epsilon: 0.1}
planning: {enabled: true, margin: 0.3, spacing: 2.0, capture: 0.5}
integration: {mode: sampled, dt: 0.1, t_final: 200.0}
"""

GOAL = (0.0, 6.0)  # reachable, around the disk from the first leg
INSIDE = (4.0, 0.0)  # the centre of obstacles[0]
ENCLOSED = (10.0, 8.0)  # inside the ring


def write_world(folder: Path) -> Path:
    path = folder / "goal_world.yaml"
    path.write_text(WORLD)
    return path
