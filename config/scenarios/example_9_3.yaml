# Example 9.3 of the paper: car-like vehicle, three hierarchical landmarks, six obstacles.
# Paper: gamma = 0.5, alpha_p = 1, beta_k = 0.0001; car values as in example_9_2.
# Not given by the paper, chosen here once and kept:
# - positions: three landmarks from (0, 0) to the target (30, 25) and six obstacles beside
#   the legs, at least ~0.5 clear of the protective circle (r_v = 2.51) along the path:
#   with beta = 1e-4 the barrier is thin, and an obstacle on a leg made the sampled and
#   paper runs collide.
# - initial heading -1.2 rad (drawn once, fixed); dt = 0.1; t_final = 200 s;
#   target radius 0.5; landmark radius 0.4; epsilon = 0.1.
name: example_9_3
description: Car through 3 hierarchical landmarks among 6 obstacles (paper Example 9.3)
model: car
rule: hierarchical
start: [0.0, 0.0, -1.2]
target: {position: [30.0, 25.0], radius: 0.5}
car: {eta: 4.0, l: 2.0, clearance: [0.2, 0.2], v_max: 1.0, chi: 1.0, phi_max: 1.1071487177940904}
landmarks:
  - [8.0, 3.0, 0.4]
  - [14.0, 12.0, 0.4]
  - [22.0, 18.0, 0.4]
obstacles:
  - [4.0, 6.0, 1.0]
  - [14.0, 4.0, 1.0]
  - [15.0, 18.0, 1.0]
  - [8.0, 14.0, 1.5]
  - [25.0, 12.0, 1.2]
  - [29.0, 18.0, 1.0]
gains: {alpha: 1.0, gamma: 0.5, beta: 0.0001, epsilon: 0.1}
integration: {mode: safe, dt: 0.1, t_final: 200.0, stop_at_target: true}
