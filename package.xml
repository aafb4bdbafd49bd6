<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lbcs_ros</name>
  <version>0.1.0</version>
  <description>
    Lyapunov-based switched controllers (LbCS) that drive a point mass or a car-like robot
    to a goal through landmarks: a ROS-free core, a simulator, a landmark detector and a
    controller node, MCAP recording and replay.
  </description>
  <maintainer email="maintainers@lbcs-ros.org">lbcs_ros maintainers</maintainer>
  <license file="LICENSE">Apache-2.0</license>

  <url type="website">https://github.com/lbcs-ros/lbcs_ros</url>
  <url type="repository">https://github.com/lbcs-ros/lbcs_ros.git</url>
  <url type="bugtracker">https://github.com/lbcs-ros/lbcs_ros/issues</url>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>launch_xml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-mcap-ros2-support</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
