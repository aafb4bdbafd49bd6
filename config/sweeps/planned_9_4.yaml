# The worlds of paper_9_4.yaml (same seeds and headings: the same 1,000 worlds) with the
# landmarks planned (`planning`: a shortest collision-free path for the car's protective
# disk plus margin, landmarks along it in path order, replans after a stall) instead of the
# 30 random ones, and the steering-feasible laws (car.steering: feasible, |w| <= |v| / rho).
# Safe RK4, dt = 0.1, t_final = 300 s, paper gains (lambda 0.05 is the least alpha_p).
name: planned_9_4
description: Example 9.4 (car) on 1,000 random worlds, random heading, planned landmarks, feasible steering
base: ../scenarios/example_9_4.yaml
worlds: {count: 1000, seed: 0}
vary:
  landmarks: {count: 30, area: [0.0, 30.0, 0.0, 30.0], radius: 0.3}
  obstacles: {count: 15, area: [0.0, 30.0, 0.0, 30.0], radius: [0.5, 1.5], min_gap: 3.0}
  start_heading: [-3.141592653589793, 3.141592653589793]
gains:
  list:
    - {lambda: 0.05, gamma: 0.05, beta: 0.001}
overrides: {integration.mode: safe, car.steering: feasible}
planning: {margin: 0.5, spacing: 2.0, capture: 0.5, replan: 3}
