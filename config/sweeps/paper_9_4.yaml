# Example 9.4 of the paper on 1,000 random worlds: car, detection rule (39), the paper's
# gains (lambda = 0.05, gamma = 0.05, beta_k = 0.001), safe RK4 (dt = 0.1, t_final =
# 300 s, from the base file), initial heading uniform in (-pi, pi) as in the paper. Each
# world re-draws the 30 landmarks and 15 obstacles (min_gap 3.0, as in the base file).
name: paper_9_4
description: Example 9.4 (car, detection) on 1,000 random worlds, random heading, paper gains
base: ../scenarios/example_9_4.yaml
worlds: {count: 1000, seed: 0}
vary:
  landmarks: {count: 30, area: [0.0, 30.0, 0.0, 30.0], radius: 0.3}
  obstacles: {count: 15, area: [0.0, 30.0, 0.0, 30.0], radius: [0.5, 1.5], min_gap: 3.0}
  start_heading: [-3.141592653589793, 3.141592653589793]
gains:
  list:
    - {lambda: 0.05, gamma: 0.05, beta: 0.001}
overrides: {integration.mode: safe}
