<!--
  The XML twin of sim.launch.py (same arguments, same nodes):
    ros2 launch lbcs_ros sim.launch.xml lockstep:=true
  With exit_on_finish (on with lockstep) the launch ends once the simulator has finished its
  run. test/acceptance/test_ros2_cli.py runs both files and compares their arguments.
-->
<launch>
  <arg name="scenario" default="$(find-pkg-share lbcs_ros)/config/scenarios/example_9_4.yaml"
       description="scenario YAML (config/scenarios/)"/>
  <arg name="params_file" default="$(find-pkg-share lbcs_ros)/config/lbcs_ros.yaml"
       description="node parameters in the --params-file format"/>
  <arg name="lockstep" default="false" description="deterministic lockstep instead of real time"/>
  <arg name="time_scale" default="1.0" description="real time: simulated seconds per wall second"/>
  <arg name="use_sim_time" default="false" description="detector and controller follow /clock"/>
  <arg name="record" default="true" description="record every topic to an MCAP bag"/>
  <arg name="bag" default="" description="bag folder (default: bags/run_&lt;time&gt;)"/>
  <arg name="record_sim_time" default="$(var lockstep)"
       description="the recorder logs on /clock (use_sim_time); default: as lockstep, so a lockstep bag plays in simulated time"/>
  <arg name="exit_on_finish" default="$(var lockstep)"
       description="end the launch when the simulator finishes its run (default: the value of lockstep)"/>
  <arg name="rviz" default="false" description="open RViz with rviz/lbcs_ros.rviz"/>

  <!-- With a recorder, step 0 waits for it too (odom and /clock), so the bag has every step. -->
  <let name="odom_peers" value="$(eval '3 if &quot;$(var record)&quot;.lower() in (&quot;true&quot;, &quot;1&quot;, &quot;yes&quot;, &quot;on&quot;) else 2')"/>
  <let name="clock_peers" value="$(eval '1 if &quot;$(var record)&quot;.lower() in (&quot;true&quot;, &quot;1&quot;, &quot;yes&quot;, &quot;on&quot;) else 0')"/>

  <!-- XML has no OnProcessExit handler: on_exit="shutdown" on one of two simulator entries. -->
  <node pkg="lbcs_ros" exec="simulator" name="simulator" output="screen"
        if="$(var exit_on_finish)" on_exit="shutdown">
    <param from="$(var params_file)"/>
    <param name="scenario" value="$(var scenario)"/>
    <param name="lockstep" value="$(var lockstep)"/>
    <param name="time_scale" value="$(var time_scale)"/>
    <param name="exit_on_finish" value="true"/>
    <param name="wait_for_subscribers" value="$(var odom_peers)"/>
    <param name="wait_for_clock_subscribers" value="$(var clock_peers)"/>
  </node>
  <node pkg="lbcs_ros" exec="simulator" name="simulator" output="screen"
        unless="$(var exit_on_finish)">
    <param from="$(var params_file)"/>
    <param name="scenario" value="$(var scenario)"/>
    <param name="lockstep" value="$(var lockstep)"/>
    <param name="time_scale" value="$(var time_scale)"/>
    <param name="exit_on_finish" value="false"/>
    <param name="wait_for_subscribers" value="$(var odom_peers)"/>
    <param name="wait_for_clock_subscribers" value="$(var clock_peers)"/>
  </node>
  <node pkg="lbcs_ros" exec="landmark_detector" name="landmark_detector" output="screen">
    <param from="$(var params_file)"/>
    <param name="scenario" value="$(var scenario)"/>
    <param name="use_sim_time" value="$(var use_sim_time)"/>
  </node>
  <node pkg="lbcs_ros" exec="controller" name="controller" output="screen">
    <param from="$(var params_file)"/>
    <param name="scenario" value="$(var scenario)"/>
    <param name="lockstep" value="$(var lockstep)"/>
    <param name="use_sim_time" value="$(var use_sim_time)"/>
  </node>
  <node pkg="lbcs_ros" exec="recorder" name="recorder" output="screen" if="$(var record)">
    <param from="$(var params_file)"/>
    <param name="output" value="$(var bag)"/>
    <param name="use_sim_time" value="$(var record_sim_time)"/>
  </node>
  <node pkg="rviz2" exec="rviz2" name="rviz2" output="screen" if="$(var rviz)"
        args="-d $(find-pkg-share lbcs_ros)/rviz/lbcs_ros.rviz">
    <param name="use_sim_time" value="$(var use_sim_time)"/>
  </node>
</launch>
