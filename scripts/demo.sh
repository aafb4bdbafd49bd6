#!/usr/bin/env bash
# The demo on a fresh machine: build (or reuse) the Jazzy venv, then run the paper's
# Example 9.4 through the simulator, landmark_detector and controller as three processes
# on loopback, and print the switching record and summary.
#   bash scripts/demo.sh [SCENARIO.yaml] [lbcs demo options]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST  # DDS never leaves this machine
venv=$(scripts/setup_env.sh jazzy | tail -n 1)
# shellcheck source=/dev/null
source "$venv/bin/activate"
# shellcheck source=scripts/ros_env.sh
source scripts/ros_env.sh
exec lbcs demo "$@"
