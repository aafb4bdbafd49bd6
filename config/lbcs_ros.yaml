# Node parameters for `--params-file` (ros2 run ... --ros-args --params-file) and the launch
# file. The scenario itself (world, gains, integration) is the `scenario` parameter, a path;
# any of its scalar values can also be set here, e.g. `gains.lambda: 0.05`.
simulator:
  ros__parameters:
    lockstep: false          # true: step k waits for the command computed from odom k
    time_scale: 1.0          # real time: simulated seconds per wall second
    publish_clock: true      # /clock, for nodes with use_sim_time
    frame_id: odom           # REP 105
    child_frame_id: base_link
    publish_tf: true         # frame_id -> child_frame_id on /tf (needs tf2_msgs)
    publish_map_odom_tf: false  # an identity map_frame_id -> frame_id on /tf_static
    map_frame_id: map
    # stamped (or Nav2's enable_stamped_cmd_vel): cmd_vel is geometry_msgs/TwistStamped;
    # unset, as Nav2 on this distro (TwistStamped from Kilted on, Twist on Jazzy).
    wait_for_subscribers: 2  # odom subscribers (detector, controller) before step 0
    wait_for_clock_subscribers: 0  # /clock subscribers (1 with a recorder)
    start_delay: 0.5         # s from looking connected to step 0 (lets DDS match both ends)
    lockstep_resend: 1.0     # s without a command before odom k is sent again
    exit_on_finish: false
    marker_rate: 5.0         # Hz (wall) of lbcs/world_markers

landmark_detector:
  ros__parameters:
    control_point_offset: 0.0  # m from the odometry frame forward to the vehicle centre
    marker_rate: 5.0
    frame_id: odom           # goals on goal_pose must be in this frame (or have none)

recorder:
  ros__parameters:
    compression: zstd        # zstd | lz4 | none
    flush_interval: 1.0      # s: a killed recorder loses at most about this much

controller:
  ros__parameters:
    lockstep: false
    # stamped / enable_stamped_cmd_vel: as the simulator's (unset: Nav2's default).
    odom_timeout: 0.5          # s: older odometry makes the controller command zero
    control_point_offset: 0.0
