# A target no robot can reach: it sits inside a closed ring of ten overlapping obstacles
# (centres 3.5 from the target, 2.16 apart, radius 1.2, so neighbours overlap by 0.24).
# With planning on (`lbcs simulate config/scenarios/enclosed_target.yaml`), the planner
# reports the ring and `lbcs simulate` exits 1 with "unreachable" before any motion.
name: enclosed_target
description: Target inside a closed ring of obstacles (reported unreachable by the planner)
model: point_mass
rule: hierarchical
start: [0.0, 0.0, 0.0]
target: {position: [20.0, 0.0], radius: 0.5}
robot_radius: 0.5
landmarks: []
obstacles:
  - [23.5, 0.0, 1.2]
  - [22.8316, 2.0572, 1.2]
  - [21.0816, 3.3287, 1.2]
  - [18.9184, 3.3287, 1.2]
  - [17.1684, 2.0572, 1.2]
  - [16.5, 0.0, 1.2]
  - [17.1684, -2.0572, 1.2]
  - [18.9184, -3.3287, 1.2]
  - [21.0816, -3.3287, 1.2]
  - [22.8316, -2.0572, 1.2]
gains: {mu: 1.0, varphi: 1.0, alpha: 0.05, gamma: 0.05, beta: 0.005, epsilon: 0.1}
planning: {enabled: true, margin: 0.5, spacing: 2.0, capture: 0.5, replan: 3}
integration: {mode: safe, dt: 0.05, t_final: 300.0}
