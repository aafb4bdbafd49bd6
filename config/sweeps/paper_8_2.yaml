# Example 8.2 of the paper on 1,000 random worlds: point mass, detection rule (39), the
# paper's gains (lambda = 0.1, gamma = 0.05, beta_k = 0.005), safe RK4 (dt = 0.01,
# t_final = 200 s, from the base file). Each world re-draws the 40 landmarks and 15
# obstacles of the base file's random sections (same area and radii) from (seed, world).
name: paper_8_2
description: Example 8.2 (point mass, detection) on 1,000 random worlds, paper gains
base: ../scenarios/example_8_2.yaml
worlds: {count: 1000, seed: 0}
vary:
  landmarks: {count: 40, area: [0.0, 30.0, 0.0, 30.0], radius: 0.3}
  obstacles: {count: 15, area: [0.0, 30.0, 0.0, 30.0], radius: [0.5, 1.5]}
gains:
  list:
    - {lambda: 0.1, gamma: 0.05, beta: 0.005}
overrides: {integration.mode: safe}
