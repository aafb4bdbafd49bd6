# Node parameters for `--params-file` (ros2 run ... --ros-args --params-file) and the launch
# file. The scenario itself (world, gains, integration) is the `scenario` parameter, a path;
# every value of its schema can also be set here, e.g. `gains.lambda: 0.05` or
# `car.steering: feasible` (a key that names no parameter stops the node with the valid names).
simulator:
  ros__parameters:
    lockstep: false          # true: step k waits for the command computed from odom k
    time_scale: 1.0          # real time: simulated seconds per wall second
    publish_clock: true      # /clock, for nodes with use_sim_time
    frame_id: odom           # REP 105
    child_frame_id: base_link
    publish_tf: true         # frame_id -> child_frame_id on /tf (needs tf2_msgs)
    # publish_map_odom_tf: map_frame_id -> frame_id (map_odom); unset = whether the scenario
    # has a map. On /tf_static, or on /tf with each odometry stamp when it drifts.
    map_frame_id: map
    map_odom: [0.0, 0.0, 0.0]        # x, y, yaw of map -> odom at t = 0 (not 0: published)
    map_odom_drift: [0.0, 0.0, 0.0]  # vx, vy, wyaw per s of simulated time
    # publish_scan: the simulated laser on scan; unset = whether the scenario has `lidar:`
    # (its keys are parameters too: lidar.beams, lidar.rate, lidar.mounting, ...).
    laser_frame: laser       # the scan's frame; base_link -> it on /tf_static
    scan_qos: sensor_data    # sensor_data (best effort, REP 2003), best_effort or reliable
    # stamped (or Nav2's enable_stamped_cmd_vel): cmd_vel is geometry_msgs/TwistStamped;
    # unset, as Nav2 on this distro (TwistStamped from Kilted on, Twist on Jazzy).
    wait_for_subscribers: 2  # odom subscribers (detector, controller) before step 0
    wait_for_clock_subscribers: 0  # /clock subscribers (1 with a recorder)
    start_delay: 0.5         # s from looking connected to step 0 (lets DDS match both ends)
    lockstep_resend: 1.0     # s without a command before odom k is sent again
    cmd_vel_timeout: 0.5     # real time: wall s without cmd_vel before the vehicle is held still
    command_wait: 0.2        # real time: wall s a step waits for the answer to the odom before it
    exit_on_finish: false
    marker_rate: 5.0         # Hz (wall) of lbcs/world_markers

landmark_detector:
  ros__parameters:
    control_point_offset: 0.0  # m from the odometry frame forward to the vehicle centre
    marker_rate: 5.0
    frame_id: odom           # goals on goal_pose must be in this frame (or have none)
    odom_qos: reliable         # reliable | best_effort | sensor_data (start-up only)

recorder:
  ros__parameters:
    compression: zstd        # zstd | lz4 | none
    flush_interval: 1.0      # s: a killed recorder loses at most about this much

controller:
  ros__parameters:
    lockstep: false
    # stamped / enable_stamped_cmd_vel: as the simulator's (unset: Nav2's default).
    odom_timeout: 0.5          # s: older odometry makes the controller command zero
    landmark_timeout: 0.5      # s: real time, an older action landmark (dead detector) too
    control_point_offset: 0.0
    odom_qos: reliable         # reliable | best_effort | sensor_data (start-up only)
    # other_robots: ["/r2/odom"] and other_robot_radii: [0.6] avoid another robot (ros.md)
    movers_timeout: 1.0        # s: a moving obstacle's source older than this is not used
