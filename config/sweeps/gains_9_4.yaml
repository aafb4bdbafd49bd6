# Three action-landmark gains lambda around the paper's 0.05 on the worlds of paper_9_4
# (same seed and headings): half, the paper's, double.
name: gains_9_4
description: Example 9.4 worlds, lambda in {0.025, 0.05, 0.1}, gamma = 0.05, beta = 0.001
base: ../scenarios/example_9_4.yaml
worlds: {count: 1000, seed: 0}
vary:
  landmarks: {count: 30, area: [0.0, 30.0, 0.0, 30.0], radius: 0.3}
  obstacles: {count: 15, area: [0.0, 30.0, 0.0, 30.0], radius: [0.5, 1.5], min_gap: 3.0}
  start_heading: [-3.141592653589793, 3.141592653589793]
gains:
  grid: {lambda: [0.025, 0.05, 0.1], gamma: [0.05], beta: [0.001]}
overrides: {integration.mode: safe}
