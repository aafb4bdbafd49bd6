# Example 8.2 of the paper: point mass, action landmarks from the detection region (Def. 8.1,
# rule (39)), random landmarks and obstacles.
# Paper: start (3, 2), target (25, 25), n = 40 landmarks, q = 15 obstacles (random),
# r = 5, psi = pi/4, mu = varphi = 1, lambda = 0.1, gamma = 0.05, beta_k = 0.005, RK4.
# Not given by the paper, chosen here once and kept:
# - dt = 0.01: near an action landmark the point mass runs at > 20 units/s with these gains
#   (lambda H is large far from the target); at dt = 0.1 RK4 oscillates and can step into an
#   obstacle (NOTES). t_final = 200 s (it arrives after about 21 s).
# - the world: drawn from the seeds below in [0, 30] x [0, 30]; landmark radius 0.3,
#   obstacle radii in [0.5, 1.5], robot radius 0.5, target radius 0.5, epsilon = 0.1.
#   Obstacles keep the robot's diameter clear of the start, the target and each other.
#   Of seeds 1..12, 10 worlds reach the target in safe and sampled mode (2 collide when
#   sampled); this one has 12 switches.
name: example_8_2
description: Point mass extracting action landmarks among random obstacles (paper Example 8.2)
model: point_mass
rule: detection
start: [3.0, 2.0, 0.0]
target: {position: [25.0, 25.0], radius: 0.5}
robot_radius: 0.5
landmarks:
  random: {count: 40, seed: 6, area: [0.0, 30.0, 0.0, 30.0], radius: 0.3}
obstacles:
  random: {count: 15, seed: 1006, area: [0.0, 30.0, 0.0, 30.0], radius: [0.5, 1.5]}
detection: {range: 5.0, half_angle: 0.7853981633974483}   # psi = pi/4
gains: {mu: 1.0, varphi: 1.0, lambda: 0.1, gamma: 0.05, beta: 0.005, epsilon: 0.1}
integration: {mode: safe, dt: 0.01, t_final: 200.0, stop_at_target: true}
