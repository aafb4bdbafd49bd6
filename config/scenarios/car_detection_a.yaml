# A detection world of our own for the car (not in the paper): the settings of Example 9.4
# (see example_9_4.yaml for every choice) in another world drawn from the seeds below; one
# of the 6 of seeds 1..24 where the unmodified laws reach the target from 8 headings.
# It arrives after about 85 s. Used by the steering-feasibility tests (car.steering: feasible).
name: car_detection_a
description: Car with a detection region in a random world of our own (seeds 1, 2001)
model: car
rule: detection
start: [3.0, 2.0, 0.7]
target: {position: [25.0, 25.0], radius: 0.5}
car: {eta: 4.0, l: 2.0, clearance: [0.2, 0.2], v_max: 1.0, chi: 1.0, phi_max: 1.1071487177940904}
landmarks:
  random: {count: 30, seed: 1, area: [0.0, 30.0, 0.0, 30.0], radius: 0.3}
obstacles:
  random: {count: 15, seed: 2001, area: [0.0, 30.0, 0.0, 30.0], radius: [0.5, 1.5], min_gap: 3.0}
detection: {range: 5.0, half_angle: 0.7853981633974483}   # psi = pi/4
gains: {mu: 1.0, varphi: 1.0, lambda: 0.05, gamma: 0.05, beta: 0.001, epsilon: 0.1}
integration: {mode: safe, dt: 0.1, t_final: 300.0, stop_at_target: true}
