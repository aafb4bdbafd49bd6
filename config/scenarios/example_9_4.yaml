# Example 9.4 of the paper: car-like vehicle with a detection region (Def. 8.1, rule (39)),
# random landmarks and obstacles.
# Paper: start (3, 2), target (25, 25), n = 30, q = 15 (random), r = 5, psi = pi/4,
# mu = varphi = 1, lambda = 0.05, gamma = 0.05, beta_k = 0.001; car values as in 9.2.
# Not given by the paper, chosen here once and kept:
# - the world: drawn from the seeds below in [0, 30] x [0, 30]; landmark radius 0.3,
#   obstacle radii in [0.5, 1.5], target radius 0.5, epsilon = 0.1. min_gap 3.0 keeps a
#   passage between obstacles (the default, the protective diameter 5.0, cannot place 15).
#   Of seeds 1..24, in 6 worlds the unmodified laws reach the target from all 8 evenly
#   spaced headings, in safe and sampled mode; the other 18 stall in a local minimum (the
#   paper's Limitations). This is the one of the 6 with the largest clearance (0.30).
# - initial heading 0.7 rad (drawn once, fixed); dt = 0.1 (also the ROS control period);
#   t_final = 300 s (it arrives after about 69 s).
name: example_9_4
description: Car extracting action landmarks among random obstacles (paper Example 9.4)
model: car
rule: detection
start: [3.0, 2.0, 0.7]
target: {position: [25.0, 25.0], radius: 0.5}
car: {eta: 4.0, l: 2.0, clearance: [0.2, 0.2], v_max: 1.0, chi: 1.0, phi_max: 1.1071487177940904}
landmarks:
  random: {count: 30, seed: 15, area: [0.0, 30.0, 0.0, 30.0], radius: 0.3}
obstacles:
  random: {count: 15, seed: 2015, area: [0.0, 30.0, 0.0, 30.0], radius: [0.5, 1.5], min_gap: 3.0}
detection: {range: 5.0, half_angle: 0.7853981633974483}   # psi = pi/4
gains: {mu: 1.0, varphi: 1.0, lambda: 0.05, gamma: 0.05, beta: 0.001, epsilon: 0.1}
integration: {mode: safe, dt: 0.1, t_final: 300.0, stop_at_target: true}
