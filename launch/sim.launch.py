# SPDX-License-Identifier: Apache-2.0
"""Simulator, landmark detector and controller for one scenario.

    ros2 launch lbcs_ros sim.launch.py scenario:=/path/to/example_9_4.yaml lockstep:=true

A lockstep run is recorded on the simulator's /clock (the recorder's use_sim_time), so the
bag spans the simulated time and plays back as the motion happened.
With exit_on_finish (on with lockstep) the launch ends, exit status 0, once the simulator has
finished its run; the recorder closes its bag first. rviz:=true opens RViz with
rviz/lbcs_ros.rviz.

For a real robot, start only landmark_detector and controller (see config/real_robot.yaml)
and remap odom and cmd_vel to the robot's topics.

Goals: RViz's "2D Goal Pose" (goal_pose, frame odom) is planned by the landmark detector
from the current pose; the plan is on /lbcs/plan (Path) and /lbcs/plan_markers.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, RegisterEventHandler, Shutdown
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    share = FindPackageShare("lbcs_ros")
    arguments = [
        DeclareLaunchArgument(
            "scenario",
            default_value=PathJoinSubstitution([share, "config", "scenarios",
                                                "example_9_4.yaml"]),
            description="scenario YAML (config/scenarios/)"),
        DeclareLaunchArgument(
            "params_file", default_value=PathJoinSubstitution([share, "config", "lbcs_ros.yaml"]),
            description="node parameters in the --params-file format"),
        DeclareLaunchArgument("lockstep", default_value="false",
                              description="deterministic lockstep instead of real time"),
        DeclareLaunchArgument("time_scale", default_value="1.0",
                              description="real time: simulated seconds per wall second"),
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              description="detector and controller follow /clock"),
        DeclareLaunchArgument("record", default_value="true",
                              description="record every topic to an MCAP bag"),
        DeclareLaunchArgument("bag", default_value="",
                              description="bag folder (default: bags/run_<time>)"),
        DeclareLaunchArgument("record_sim_time", default_value=LaunchConfiguration("lockstep"),
                              description="the recorder logs on /clock (use_sim_time); "
                                          "default: as lockstep, so a lockstep bag plays in "
                                          "simulated time"),
        DeclareLaunchArgument("exit_on_finish", default_value=LaunchConfiguration("lockstep"),
                              description="end the launch when the simulator finishes its run "
                              "(default: the value of lockstep)"),
        DeclareLaunchArgument("rviz", default_value="false",
                              description="open RViz with rviz/lbcs_ros.rviz"),
    ]
    scenario = LaunchConfiguration("scenario")
    params_file = LaunchConfiguration("params_file")
    lockstep = LaunchConfiguration("lockstep")
    use_sim_time = LaunchConfiguration("use_sim_time")
    exit_on_finish = LaunchConfiguration("exit_on_finish")
    record = LaunchConfiguration("record")
    # With a recorder, step 0 waits for it too (odom and /clock), so the bag has every step.
    recording = ["'", record, "'.lower() in ('true', '1', 'yes', 'on')"]
    simulator = Node(package="lbcs_ros", executable="simulator", name="simulator",
                     output="screen",
                     parameters=[params_file, {"scenario": scenario, "lockstep": lockstep,
                                               "time_scale": LaunchConfiguration("time_scale"),
                                               "exit_on_finish": exit_on_finish,
                                               "wait_for_subscribers": PythonExpression(
                                                   ["3 if ", *recording, " else 2"]),
                                               "wait_for_clock_subscribers": PythonExpression(
                                                   ["1 if ", *recording, " else 0"])}])
    nodes = [
        simulator,
        Node(package="lbcs_ros", executable="landmark_detector", name="landmark_detector",
             output="screen",
             parameters=[params_file, {"scenario": scenario, "use_sim_time": use_sim_time}]),
        Node(package="lbcs_ros", executable="controller", name="controller", output="screen",
             parameters=[params_file, {"scenario": scenario, "lockstep": lockstep,
                                       "use_sim_time": use_sim_time}]),
        Node(package="lbcs_ros", executable="recorder", name="recorder", output="screen",
             condition=IfCondition(record),
             parameters=[params_file, {"output": LaunchConfiguration("bag"),
                                       "use_sim_time": LaunchConfiguration("record_sim_time")}]),
        Node(package="rviz2", executable="rviz2", name="rviz2", output="screen",
             condition=IfCondition(LaunchConfiguration("rviz")),
             arguments=["-d", PathJoinSubstitution([share, "rviz", "lbcs_ros.rviz"])],
             parameters=[{"use_sim_time": use_sim_time}]),
    ]
    # The other nodes get SIGINT and end cleanly; the recorder closes its bag.
    end = RegisterEventHandler(
        OnProcessExit(target_action=simulator,
                      on_exit=[Shutdown(reason="the simulator finished its run")]),
        condition=IfCondition(exit_on_finish))
    return LaunchDescription([*arguments, *nodes, end])
