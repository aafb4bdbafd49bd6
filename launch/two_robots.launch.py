# SPDX-License-Identifier: Apache-2.0
"""Two robots on one domain, under /r1 and /r2: each its own simulator, landmark detector
and controller, each controller avoiding the other robot through its odometry.

    ros2 launch lbcs_ros two_robots.launch.py geometry:=crossing lockstep:=true

`geometry` picks the scenario pair config/scenarios/two_robots_<geometry>_r1.yaml and _r2
(head_on or crossing). One world frame: both simulators stamp odom in frame `odom` (child
frames r1/base_link and r2/base_link) and start at their scenario's start; neither
publishes /clock (the nodes run on their own clocks). Each controller lists the other's
odometry in `other_robots` with `other_robot_radii` (docs/ros.md, "Two robots"). In
lockstep the two controllers step together; the launch ends when both simulators finish.
"""

from collections.abc import Callable

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit
from launch.events.process import ProcessExited
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

ROBOTS = ("r1", "r2")
# The other robot's 0.5 m disk and 0.1 m for what it may do that its newest odometry does
# not tell yet (one odometry period at 1 m/s).
OTHER_RADIUS = 0.6


def both_finished(robot: str, exited: set[str]
                  ) -> Callable[[ProcessExited, LaunchContext], list[Shutdown]]:
    """The exit handler of `robot`'s simulator: the launch ends once both have exited."""

    def on_exit(event: ProcessExited, context: LaunchContext) -> list[Shutdown]:
        exited.add(robot)
        return [Shutdown(reason="both simulators finished")] if len(exited) == 2 else []
    return on_exit


def generate_launch_description() -> LaunchDescription:
    share = FindPackageShare("lbcs_ros")
    arguments = [
        DeclareLaunchArgument("geometry", default_value="head_on",
                              description="head_on or crossing (the scenario pair)"),
        DeclareLaunchArgument("lockstep", default_value="false",
                              description="deterministic lockstep instead of real time"),
        DeclareLaunchArgument("time_scale", default_value="1.0",
                              description="real time: simulated seconds per wall second"),
    ]
    lockstep = LaunchConfiguration("lockstep")
    nodes, simulators = [], []
    for robot in ROBOTS:
        other = ROBOTS[1 - ROBOTS.index(robot)]
        name = PythonExpression(["'two_robots_' + '", LaunchConfiguration("geometry"),
                                 f"' + '_{robot}.yaml'"])
        scenario = PathJoinSubstitution([share, "config", "scenarios", name])
        simulator = Node(
            package="lbcs_ros", executable="simulator", name="simulator", namespace=robot,
            output="screen",
            parameters=[{"scenario": scenario, "lockstep": lockstep,
                         "time_scale": LaunchConfiguration("time_scale"),
                         "exit_on_finish": True, "publish_clock": False,
                         "child_frame_id": f"{robot}/base_link",
                         # its detector and controller, and the other robot's controller
                         "wait_for_subscribers": 3}])
        simulators.append(simulator)
        nodes += [
            simulator,
            Node(package="lbcs_ros", executable="landmark_detector", name="landmark_detector",
                 namespace=robot, output="screen", parameters=[{"scenario": scenario}]),
            Node(package="lbcs_ros", executable="controller", name="controller",
                 namespace=robot, output="screen",
                 parameters=[{"scenario": scenario, "lockstep": lockstep,
                              "other_robots": [f"/{other}/odom"],
                              "other_robot_radii": [OTHER_RADIUS]}]),
        ]
    exited: set[str] = set()
    done = [RegisterEventHandler(OnProcessExit(target_action=sim,
                                               on_exit=both_finished(robot, exited)))
            for robot, sim in zip(ROBOTS, simulators, strict=True)]
    return LaunchDescription([*arguments, *nodes, *done])
