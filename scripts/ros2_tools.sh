#!/usr/bin/env bash
# Put the real ROS 2 command-line tools (ros2 run/launch/param/topic, launch_ros) and the
# tf2_msgs interface package into a venv made by scripts/setup_env.sh, from the ros2-tools
# folder beside the clone (../shared/ros2-tools; LBCS_ROS2_TOOLS names another one).
#
#   scripts/ros2_tools.sh VENV        then: source VENV/ros2-tools/activate
#
# The folder's install.sh writes only into VENV (VENV/ros2-tools and VENV's site-packages),
# so the folder itself may be read-only. Without the folder this prints why and exits 0: a
# machine with ROS 2 installed has these tools already, and the tests that need them skip.
# Prints the activate script's path on the last line of stdout when the tools are there.
set -euo pipefail
[[ $# -eq 1 ]] || { echo "usage: $0 VENV" >&2; exit 2; }
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
tools=${LBCS_ROS2_TOOLS:-$repo/../shared/ros2-tools}
if [[ ! -x $tools/install.sh ]]; then
    echo "ros2_tools: no $tools/install.sh; ros2 launch/run and tf2_msgs come from a ROS 2" \
        "install instead (the tests that need them skip)" >&2
    exit 0
fi
# install.sh runs pip and colcon with the venv's python; another venv's bootstrap guard
# would keep that venv's libraries on the path.
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE
"$tools/install.sh" "$1" >&2
echo "$(cd "$1" && pwd)/ros2-tools/activate"
