# Two robots on one domain (launch/two_robots.launch.py, docs/ros.md "Two robots"): one
# of a pair of scenarios in one world frame (both simulators stamp odom in frame odom and
# start at their scenario's start).
# r2 drives north from (6, 0) to (6, 12); r1 (two_robots_crossing_r1.yaml) drives east;
# their straight paths cross at 90 degrees at (6, 6).
# Each controller lists the other's odometry (other_robots) and passes it on the right
# (docs/theory.md, "Moving obstacles"). Nothing else is in the world.
# Chosen once and kept: point masses of radius 0.5 at up to 1 m/s, gamma 0.05 (the paper's
# 8.2), alpha 0.01 for the target (no landmarks), epsilon 0.1, dt = 0.1, t_final 60 s.
name: two_robots_crossing_r2
description: r2 of two robots whose paths cross at 90 degrees
model: point_mass
rule: hierarchical
start: [6.0, 0.0, 1.5707963267948966]
target: {position: [6.0, 12.0], radius: 0.3}
robot_radius: 0.5
v_max: 1.0
landmarks: []
obstacles: []
gains: {mu: 1.0, varphi: 1.0, alpha: 0.01, gamma: 0.05, epsilon: 0.1}
integration: {mode: safe, dt: 0.1, t_final: 60.0, stop_at_target: true}
