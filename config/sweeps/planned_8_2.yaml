# The worlds of paper_8_2.yaml (same seeds: the same 1,000 worlds) with the landmarks
# planned (`planning`: a shortest collision-free path for the robot's disk plus margin,
# landmarks along it in path order, replans after a stall) instead of the 40 random ones.
# Safe RK4, dt = 0.01, t_final = 200 s, paper gains (lambda 0.1 is the least alpha_p).
name: planned_8_2
description: Example 8.2 (point mass) on 1,000 random worlds, planned landmarks
base: ../scenarios/example_8_2.yaml
worlds: {count: 1000, seed: 0}
vary:
  landmarks: {count: 40, area: [0.0, 30.0, 0.0, 30.0], radius: 0.3}
  obstacles: {count: 15, area: [0.0, 30.0, 0.0, 30.0], radius: [0.5, 1.5]}
gains:
  list:
    - {lambda: 0.1, gamma: 0.05, beta: 0.005}
overrides: {integration.mode: safe}
planning: {margin: 0.5, spacing: 2.0, capture: 0.5, replan: 3}
