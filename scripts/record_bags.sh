#!/usr/bin/env bash
# Record the sample bags in bags/: each paper example that runs through the nodes
# (lockstep, so every recording is deterministic), with the package's own recorder on the
# simulator's /clock (use_sim_time): each bag spans its run's simulated time.
#   bash scripts/record_bags.sh            (in a venv made by scripts/setup_env.sh)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# shellcheck source=scripts/ros_env.sh
source scripts/ros_env.sh
# 6.1 (50,000 steps to t = 5000) is too long for a sample, and 7.2 (NOTES: beta = 1e-8)
# reaches its target sampled only through the held-command guard; 8.2 is the point-mass example.
for name in example_8_2 example_9_2 example_9_3 example_9_4; do
    rm -rf "bags/$name"
    lbcs demo "config/scenarios/$name.yaml" --record "bags/$name" | tail -n 3
done
# 9.4 again with planned landmarks: the plan on lbcs/plan, lbcs/plan_markers and
# lbcs/plan_stamp (the RViz and Foxglove files are checked against this bag too).
rm -rf bags/planned_9_4
lbcs demo config/scenarios/example_9_4.yaml --plan --record bags/planned_9_4 | tail -n 3
du -sh bags/*/
