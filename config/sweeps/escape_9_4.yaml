# The worlds of paper_9_4.yaml (same seeds, so the same 1,000 worlds) with the escape from
# local minima switched on, alone and with the steering-feasible laws (car.steering:
# feasible, which keep |w| <= |v| / rho): how many of paper_9_4's stalls they resolve.
name: escape_9_4
description: Example 9.4 (car, detection) on 1,000 random worlds, random heading, paper gains
base: ../scenarios/example_9_4.yaml
worlds: {count: 1000, seed: 0}
vary:
  landmarks: {count: 30, area: [0.0, 30.0, 0.0, 30.0], radius: 0.3}
  obstacles: {count: 15, area: [0.0, 30.0, 0.0, 30.0], radius: [0.5, 1.5], min_gap: 3.0}
  start_heading: [-3.141592653589793, 3.141592653589793]
gains:
  list:
    - {lambda: 0.05, gamma: 0.05, beta: 0.001, escape.enabled: true, car.steering: paper}
    - {lambda: 0.05, gamma: 0.05, beta: 0.001, escape.enabled: true, car.steering: feasible}
overrides: {integration.mode: safe}
