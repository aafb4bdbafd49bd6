# A hand-built world with a known local minimum (the paper's Limitations): the target lies
# straight behind a wall of three overlapping obstacles, on the line from the start. Along
# that line the barrier's push balances the target's pull in front of the wall, so the
# paper's laws bring the point mass to rest there, about 5.9 from the target: a stall.
# With escape: {enabled: false, alpha: 0.01}   # the virtual landmark's gain a virtual landmark beside the wall leads it round.
name: local_minimum
description: Target behind a wide obstacle (a local minimum of L)
model: point_mass
rule: hierarchical
start: [0.0, 0.0, 0.0]
target: {position: [20.0, 0.0], radius: 0.5}
robot_radius: 0.5
landmarks: []
obstacles:
  - [10.0, -3.0, 1.8]
  - [10.0, 0.0, 1.8]
  - [10.0, 3.0, 1.8]
gains: {mu: 1.0, varphi: 1.0, alpha: 0.001, gamma: 0.05, beta: 0.05, epsilon: 0.1}
stall: {speed: 1.0e-3, gradient: 1.0e-3, dwell: 5.0}
escape: {enabled: false, alpha: 0.01}   # the virtual landmark's gain
integration: {mode: safe, dt: 0.05, t_final: 300.0}
