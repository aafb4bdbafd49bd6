# Example 8.2 of the paper (example_8_2.yaml, the same world) with two disks that cross the
# robot's way at constant velocity (issue 20: moving obstacles known exactly). The nodes move
# them with the simulator's time: the controller commands among them as `lbcs simulate --mode
# sampled` does (W_k (24) at o_k(t), the held-command guard over the hold), the simulator's
# scan and markers show them, and its collision check names the kind (the robot's, struck).
# The disks (not from the paper, chosen once and kept): radius 0.5, the first crossing the
# way near (7.0, 8.7) at about t = 2.3 s at 1 m/s, the second near (19.5, 18.7) at about
# t = 8 s at 0.5 m/s the other way. Sampled, the robot arrives at t = 25.2 s, 0.23 m from
# the second (its gap to the disk's reach), with no collision.
name: moving_known
description: Example 8.2's world with two disks crossing the robot's way (moving obstacles)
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
moving_obstacles:   # beta: the one value above for these too
  - {radius: 0.5, position: [5.38, 10.31], velocity: [0.707, -0.707]}
  - {radius: 0.5, position: [22.33, 15.87], velocity: [-0.354, 0.354]}
