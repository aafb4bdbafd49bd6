# A car-like robot whose odometry is at the rear axle (the paper's (x, y) is the centre,
# eta/2 ahead of it) and whose base takes TwistStamped. Start only the two nodes:
#   ros2 run lbcs_ros landmark_detector --ros-args --params-file config/real_robot.yaml \
#       -p scenario:=my_site.yaml -r odom:=/robot/odom
#   ros2 run lbcs_ros controller --ros-args --params-file config/real_robot.yaml \
#       -p scenario:=my_site.yaml -r odom:=/robot/odom -r cmd_vel:=/robot/cmd_vel
landmark_detector:
  ros__parameters:
    control_point_offset: 2.0  # eta / 2 for eta = 4 m
    frame_id: odom             # the robot's odometry frame: RViz goals must be in it
    odom_qos: sensor_data      # the base publishes odometry best effort (REP 2003)
    use_sim_time: false

controller:
  ros__parameters:
    control_point_offset: 2.0
    stamped: true
    odom_timeout: 0.3          # s without odometry: command zero once
    landmark_timeout: 0.3      # s without the detector's answer: command zero
    odom_qos: sensor_data
    v_max: 0.8                 # m/s, below the scenario's car.v_max
    max_speed: 1.0             # m/s, the base's own limit: v_max can never be set above it
    use_sim_time: false
