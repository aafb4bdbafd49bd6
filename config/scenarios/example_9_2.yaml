# Example 9.2 of the paper: car-like vehicle (41) with the steering laws (43)/(46),
# five landmarks in hierarchical order, no obstacles.
# Paper: gamma = 0.5, alpha_p = 1; for every car example eps1 = eps2 = 0.2, l = 2, eta = 4,
# r_v ~ 2.51, v_max = 1, phi_max = atan 2, chi = 1, initial heading random in (-pi, pi).
# Not given by the paper, chosen here once and kept:
# - positions: a zig-zag of five landmarks from (0, 0) to the target (30, 30).
# - initial heading 0.7 rad (drawn once from U(-pi, pi) and fixed, so runs compare).
# - dt = 0.1, t_final = 200 s (it arrives after about 61 s); target radius 0.5;
#   landmark radius 0.4; epsilon = 0 (no obstacles, so (25) is (11)).
name: example_9_2
description: Car through 5 hierarchical landmarks, no obstacles (paper Example 9.2)
model: car
rule: hierarchical
start: [0.0, 0.0, 0.7]
target: {position: [30.0, 30.0], radius: 0.5}
car: {eta: 4.0, l: 2.0, clearance: [0.2, 0.2], v_max: 1.0, chi: 1.0, phi_max: 1.1071487177940904}
landmarks:
  - [6.0, 2.0, 0.4]
  - [10.0, 8.0, 0.4]
  - [16.0, 10.0, 0.4]
  - [22.0, 16.0, 0.4]
  - [26.0, 24.0, 0.4]
obstacles: []
gains: {alpha: 1.0, gamma: 0.5, epsilon: 0.0}
integration: {mode: safe, dt: 0.1, t_final: 200.0, stop_at_target: true}
