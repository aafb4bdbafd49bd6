# Example 6.1 of the paper: point mass, landmarks in hierarchical order, no obstacles.
# Paper: n = 3, mu = varphi = 1, alpha_p = 0.05, gamma = 0.00003, RK4, dt = 0.1,
# t in [0, 5000]. Reported: S1 = [0, 416.5], S2 = [416.6, 1091.0], S3 = [1091.1, 2839.4].
# Not given by the paper, chosen here once and kept:
# - positions: the paper gives none. With these gains the motion is slow only in a small
#   world (speed grows like alpha d^3), so the world spans one unit; this one switches at
#   289.2, 894.6 and 2333.4, the same order as the paper's record.
# - radii: landmarks 0.03, target 0.1, robot 0.02 (the point mass is a small disk).
# - epsilon = 0: with no obstacles H = R and (25) is (11).
name: example_6_1
description: Point mass through 3 hierarchical landmarks, no obstacles (paper Example 6.1)
model: point_mass
rule: hierarchical
start: [0.0, 0.0, 0.0]
target: {position: [0.8, 0.6], radius: 0.1}
robot_radius: 0.02
landmarks:
  - [0.2, 0.1, 0.03]
  - [0.4, 0.3, 0.03]
  - [0.6, 0.4, 0.03]
obstacles: []
gains: {mu: 1.0, varphi: 1.0, alpha: 0.05, gamma: 0.00003, epsilon: 0.0}
# This one-unit world is slow by design (its slowest point outside the target moves at
# 8.5e-6 units/s), so the stall test's default thresholds (1e-3) would fire.
stall: {speed: 1.0e-6, gradient: 1.0e-6, dwell: 50.0}
integration:
  mode: safe
  dt: 0.1
  t_final: 5000.0
  stop_at_target: false   # the paper integrates to t = 5000 whatever happens
# For --plan (planned landmarks): this world is about 1 m across, so the planning defaults
# (sized for the 30 m worlds of 8.2 and 9.4) are scaled down here.
planning: {enabled: false, margin: 0.02, spacing: 0.2, capture: 0.05, replan: 3}
