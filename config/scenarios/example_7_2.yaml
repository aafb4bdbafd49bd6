# Example 7.2 of the paper: point mass, hierarchical landmarks, 6 obstacles.
# Paper: n = 3, mu = varphi = 1, alpha_p = 0.6, gamma = 0.0008, beta_k = 1e-8, RK4,
# dt = 0.1, t in [0, 350]. Reported: S1 = [0, 28.9], S2 = [29.0, 74.0], S3 = [74.1, 186.5].
# Not given by the paper, chosen here once and kept:
# - positions: the landmark layout of example_6_1 (one-unit world), plus 6 obstacles placed
#   by hand beside the path ("randomly generated" in the paper; a fixed list here so the
#   world is the same for everyone). obstacles[1] sits close to the path on purpose.
#   Switches at 20.0, 61.5 and 153.7.
# - epsilon = 0.01 (H = R + eps^2, (23)); radii as in example_6_1.
# With beta = 1e-8 the barrier is felt only within ~1e-3 of a disk: in `paper` mode one RK4
# step of 0.1 crosses that band and enters an obstacle at t ~ 21 (reported as a
# collision); `safe` mode halves those steps and passes at 0.0011 from it.
name: example_7_2
description: Point mass through 3 hierarchical landmarks among 6 obstacles (paper Example 7.2)
model: point_mass
rule: hierarchical
start: [0.0, 0.0, 0.0]
target: {position: [0.8, 0.6], radius: 0.1}
robot_radius: 0.02
landmarks:
  - [0.2, 0.1, 0.03]
  - [0.4, 0.3, 0.03]
  - [0.6, 0.4, 0.03]
obstacles:
  - [0.10, 0.20, 0.05]
  - [0.30, 0.15, 0.04]
  - [0.50, 0.25, 0.04]
  - [0.32, 0.45, 0.05]
  - [0.70, 0.35, 0.05]
  - [0.62, 0.62, 0.05]
gains: {mu: 1.0, varphi: 1.0, alpha: 0.6, gamma: 0.0008, beta: 1.0e-8, epsilon: 0.01}
# This one-unit world is slow by design (its slowest point outside the target moves at
# 2.3e-4 units/s), so the stall test's default thresholds (1e-3) would fire.
stall: {speed: 1.0e-5, gradient: 1.0e-5, dwell: 50.0}
integration:
  mode: safe
  dt: 0.1
  t_final: 350.0
  stop_at_target: false   # the paper integrates to t = 350
# For --plan (planned landmarks): this world is about 1 m across, so the planning defaults
# (sized for the 30 m worlds of 8.2 and 9.4) are scaled down here.
planning: {enabled: false, margin: 0.02, spacing: 0.2, capture: 0.05, replan: 3}
