# Two robots on one domain (launch/two_robots.launch.py, docs/ros.md "Two robots"): one
# of a pair of scenarios in one world frame (both simulators stamp odom in frame odom and
# start at their scenario's start).
# r2 drives west from (12, 0) to (0, 0); r1 (two_robots_head_on_r1.yaml) drives east;
# their straight paths cross head-on at (6, 0).
# Each controller lists the other's odometry (other_robots) and passes it on the right
# (docs/theory.md, "Moving obstacles"). Nothing else is in the world.
# Chosen once and kept: point masses of radius 0.5 at up to 1 m/s, gamma 0.05 (the paper's
# 8.2), alpha 0.01 for the target (no landmarks), epsilon 0.1, dt = 0.1, t_final 60 s.
name: two_robots_head_on_r2
description: r2 of two robots whose paths cross head-on
model: point_mass
rule: hierarchical
start: [12.0, 0.0, 3.141592653589793]
target: {position: [0.0, 0.0], radius: 0.3}
robot_radius: 0.5
v_max: 1.0
landmarks: []
obstacles: []
gains: {mu: 1.0, varphi: 1.0, alpha: 0.01, gamma: 0.05, epsilon: 0.1}
integration: {mode: safe, dt: 0.1, t_final: 60.0, stop_at_target: true}
