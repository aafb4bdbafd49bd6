# The worlds of paper_8_2.yaml (same seeds, so the same 1,000 worlds) with the escape from
# local minima switched on (escape.enabled: a virtual landmark beside the blocking
# obstacle, lbcs_ros/core/stall.py): how many of paper_8_2's stalls it resolves.
name: escape_8_2
description: Example 8.2 (point mass, detection) on 1,000 random worlds, paper gains
base: ../scenarios/example_8_2.yaml
worlds: {count: 1000, seed: 0}
vary:
  landmarks: {count: 40, area: [0.0, 30.0, 0.0, 30.0], radius: 0.3}
  obstacles: {count: 15, area: [0.0, 30.0, 0.0, 30.0], radius: [0.5, 1.5]}
gains:
  list:
    - {lambda: 0.1, gamma: 0.05, beta: 0.005, escape.enabled: true}
overrides: {integration.mode: safe}
