# Three action-landmark gains lambda around the paper's 0.1 on the worlds of paper_8_2
# (same seed, so world i is the same world in both sweeps): half, the paper's, double.
name: gains_8_2
description: Example 8.2 worlds, lambda in {0.05, 0.1, 0.2}, gamma = 0.05, beta = 0.005
base: ../scenarios/example_8_2.yaml
worlds: {count: 1000, seed: 0}
vary:
  landmarks: {count: 40, area: [0.0, 30.0, 0.0, 30.0], radius: 0.3}
  obstacles: {count: 15, area: [0.0, 30.0, 0.0, 30.0], radius: [0.5, 1.5]}
gains:
  grid: {lambda: [0.05, 0.1, 0.2], gamma: [0.05], beta: [0.005]}
overrides: {integration.mode: safe}
