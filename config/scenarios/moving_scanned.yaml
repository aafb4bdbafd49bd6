# Example 8.2's point mass and world (config/scenarios/example_8_2.yaml) with two disks
# crossing its way, seen only through a simulated lidar (360 beams, 12 m, 10 Hz): each
# scan's returns are clustered and tracked (a constant-velocity Kalman filter per track,
# perception.tracker), and the tracks are the moving obstacles of (24), of the guard and
# of the safe step, at their predicted positions (docs/scans.md, docs/theory.md "Moving
# obstacles"). The 15 still disks are known. Without the disks the robot passes
# (16.8, 17.2) near t = 5 s, where the first one crosses.
#   lbcs simulate config/scenarios/moving_scanned.yaml
name: moving_scanned
description: Example 8.2 with two disks crossing its way, seen only by a simulated lidar and tracked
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
lidar: {beams: 360, range_max: 12.0}
moving_obstacles:
  - {radius: 0.8, position: [15.8, 19.45], velocity: [0.2, -0.45]}
  - {radius: 0.6, position: [14.0, 4.0], velocity: [-0.1, 0.4]}
