"""Simulator, landmark detector and controller for one scenario.

    ros2 launch lbcs_ros sim.launch.py scenario:=/path/to/example_9_4.yaml lockstep:=true

For a real robot, start only landmark_detector and controller (see config/real_robot.yaml)
and remap odom and cmd_vel to the robot's topics.

Goals: RViz's "2D Goal Pose" (goal_pose, frame odom) is planned by the landmark detector
from the current pose; the plan is on /lbcs/plan (Path) and /lbcs/plan_markers.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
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
    ]
    scenario = LaunchConfiguration("scenario")
    params_file = LaunchConfiguration("params_file")
    lockstep = LaunchConfiguration("lockstep")
    use_sim_time = LaunchConfiguration("use_sim_time")
    nodes = [
        Node(package="lbcs_ros", executable="simulator", name="simulator", output="screen",
             parameters=[params_file, {"scenario": scenario, "lockstep": lockstep,
                                       "time_scale": LaunchConfiguration("time_scale")}]),
        Node(package="lbcs_ros", executable="landmark_detector", name="landmark_detector",
             output="screen",
             parameters=[params_file, {"scenario": scenario, "use_sim_time": use_sim_time}]),
        Node(package="lbcs_ros", executable="controller", name="controller", output="screen",
             parameters=[params_file, {"scenario": scenario, "lockstep": lockstep,
                                       "use_sim_time": use_sim_time}]),
        Node(package="lbcs_ros", executable="recorder", name="recorder", output="screen",
             condition=IfCondition(LaunchConfiguration("record")),
             parameters=[params_file, {"output": LaunchConfiguration("bag")}]),
    ]
    return LaunchDescription(arguments + nodes)
