# shellcheck shell=bash
# Source this (after activating a venv made by scripts/setup_env.sh):  . scripts/ros_env.sh
# Keeps DDS discovery and traffic on this machine and picks a ROS domain of its own.

# Hard rule: DDS never leaves loopback. LOCALHOST is the fallback; with the Fast DDS profile
# config/fastdds_localhost.xml (loopback-only transports; rmw_fastrtps keeps them as they are
# only in SYSTEM_DEFAULT range) nothing binds a non-loopback address either: see
# lbcs_ros/ros/dds.py, test/acceptance/test_loopback_only.py.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# Peers or a discovery server named here would be contacted even in LOCALHOST mode.
unset ROS_STATIC_PEERS ROS_DISCOVERY_SERVER ROS_LOCALHOST_ONLY

# The profile, and a domain of its own (1..100) that no participant on this machine uses,
# unless the caller chose one: an explicit ROS_DOMAIN_ID is kept (with a warning when it is
# in use). Without the package importable: a random domain, and LOCALHOST.
if _lbcs_env=$(python -m lbcs_ros.ros.dds env 2>/dev/null); then
    eval "$_lbcs_env"
elif [ -z "${ROS_DOMAIN_ID:-}" ]; then
    ROS_DOMAIN_ID=$(( ($$ + $(date +%s)) % 100 + 1 ))
    export ROS_DOMAIN_ID
fi
unset _lbcs_env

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
