# shellcheck shell=bash
# Source this (after activating a venv made by scripts/setup_env.sh):  . scripts/ros_env.sh
# Keeps DDS discovery and traffic on this machine and picks a ROS domain of its own.

# Hard rule: DDS never leaves loopback. With LOCALHOST, rmw_fastrtps sends discovery only to
# 127.0.0.1 (verified with strace: test/test_loopback_only.py).
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# Peers or a discovery server named here would be contacted even in LOCALHOST mode.
unset ROS_STATIC_PEERS ROS_DISCOVERY_SERVER ROS_LOCALHOST_ONLY

# A domain of its own (1..100) unless the caller chose one, so parallel runs never meet.
if [ -z "${ROS_DOMAIN_ID:-}" ]; then
    ROS_DOMAIN_ID=$(( ($$ + $(date +%s)) % 100 + 1 ))
    export ROS_DOMAIN_ID
fi

export RMW_IMPLEMENTATION=rmw_fastrtps_cpp

if [ -n "${VIRTUAL_ENV:-}" ]; then
    # The ROS wheels install their ament index (share/, lib/) straight into the venv prefix.
    export AMENT_PREFIX_PATH="$VIRTUAL_ENV"
    # The wheels' start-up hook re-execs python once to set LD_LIBRARY_PATH and marks that
    # with this variable; one inherited from another venv would leave its libraries in place.
    unset _ROS_WHEELS_BOOTSTRAP_COMPLETE
    # ros2 run/launch/param/topic and tf2_msgs, when scripts/ros2_tools.sh put them in; else
    # tf2_msgs alone, when scripts/build_tf2_msgs.sh built it.
    if [ -f "$VIRTUAL_ENV/ros2-tools/activate" ]; then
        # shellcheck source=/dev/null
        . "$VIRTUAL_ENV/ros2-tools/activate"
    elif [ -f "$VIRTUAL_ENV/tf2_msgs/activate" ]; then
        # shellcheck source=/dev/null
        . "$VIRTUAL_ENV/tf2_msgs/activate"
    fi
fi
