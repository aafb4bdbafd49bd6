# Example 9.4's car with its landmarks planned (as config/sweeps/planned_9_4.yaml, world 2),
# 7 of its 15 disks moved to unknown_obstacles: the planner, the potentials (24) and the
# guard see them only once the simulated lidar (360 beams, 12 m, 10 Hz) has found them;
# a scan that shows the plan blocked replans from where the robot is (docs/scans.md).
#   lbcs simulate config/scenarios/unknown_obstacles.yaml && lbcs plot ...
name: unknown_obstacles
description: Example 9.4's car, landmarks planned, 7 of its 15 disks found only by a simulated lidar
model: car
rule: detection
start: [3.0, 2.0, -1.9884592579539262]
target:
  position: [25.0, 25.0]
  radius: 0.5
car:
  eta: 4.0
  l: 2.0
  clearance: [0.2, 0.2]
  v_max: 1.0
  chi: 1.0
  phi_max: 1.1071487177940904
  steering: feasible
landmarks:
- [23.41, 29.669, 0.3]
- [18.638, 9.851, 0.3]
- [15.867, 0.815, 0.3]
- [20.446, 7.537, 0.3]
- [29.895, 8.277, 0.3]
- [23.294, 28.381, 0.3]
- [13.788, 11.036, 0.3]
- [5.207, 10.029, 0.3]
- [12.502, 22.209, 0.3]
- [12.876, 13.476, 0.3]
- [21.807, 29.643, 0.3]
- [22.971, 26.399, 0.3]
- [8.252, 13.421, 0.3]
- [28.883, 5.651, 0.3]
- [6.012, 17.055, 0.3]
- [27.791, 25.828, 0.3]
- [10.101, 14.784, 0.3]
- [9.091, 25.713, 0.3]
- [28.034, 3.847, 0.3]
- [8.254, 14.753, 0.3]
- [7.195, 28.412, 0.3]
- [4.084, 8.069, 0.3]
- [1.339, 3.862, 0.3]
- [6.52, 0.046, 0.3]
- [17.897, 9.458, 0.3]
- [2.694, 10.786, 0.3]
- [23.39, 29.136, 0.3]
- [9.055, 16.694, 0.3]
- [29.403, 27.858, 0.3]
- [7.305, 14.649, 0.3]
obstacles:
- [18.176, 3.859, 0.612]
- [9.99, 10.097, 0.683]
- [23.049, 4.305, 0.612]
- [11.675, 28.461, 0.84]
- [29.598, 19.268, 0.717]
- [23.66, 13.891, 0.562]
- [17.619, 14.637, 1.438]
- [10.766, 3.364, 1.224]
detection: {range: 5.0, half_angle: 0.7853981633974483}
gains: {mu: 1.0, varphi: 1.0, lambda: 0.05, gamma: 0.05, beta: 0.001, epsilon: 0.1}
integration: {mode: safe, dt: 0.1, t_final: 300.0, stop_at_target: true}
planning: {enabled: true, margin: 0.5, spacing: 2.0, capture: 0.5, replan: 3}
unknown_obstacles:
- [2.573, 22.01, 1.39]
- [8.694, 21.433, 1.331]
- [16.982, 29.404, 0.665]
- [0.598, 16.626, 0.973]
- [28.605, 14.281, 1.207]
- [17.711, 20.58, 0.549]
- [13.172, 18.192, 0.57]
lidar: {beams: 360, range_max: 12.0}
