<!-- Launch the rollover monitor: ros2 launch tank_slosh_ros monitor.launch.xml
     The same arguments and defaults as monitor.launch.py (test/test_launch.py checks both). -->
<launch>
  <arg name="params_file" default="$(find-pkg-share tank_slosh_ros)/config/tank_semitrailer.yaml"
       description="the vehicle's ROS 2 parameter file"/>
  <arg name="namespace" default="" description="the node's namespace"/>
  <arg name="use_sim_time" default="false" description="run on /clock"/>
  <arg name="imu_topic" default="imu/data" description="sensor_msgs/Imu input"/>
  <arg name="steering_topic" default="steering_angle"
       description="steering input (std_msgs/Float64 or JointState)"/>
  <arg name="odom_topic" default="odom"
       description="speed input (nav_msgs/Odometry or TwistStamped)"/>
  <arg name="log_level" default="info" description="debug, info, warn or error"/>
  <arg name="lifecycle" default="false"
       description="run the managed (lifecycle) node: configure and activate through change_state"/>
  <arg name="autostart" default="true"
       description="with lifecycle: configure and activate at once, without a lifecycle manager"/>
  <node pkg="tank_slosh_ros" exec="monitor" name="tank_slosh_monitor" namespace="$(var namespace)"
        output="screen"
        args="--lifecycle $(var lifecycle) --autostart $(var autostart) --ros-args --log-level $(var log_level)">
    <param from="$(var params_file)"/>
    <param name="use_sim_time" value="$(var use_sim_time)"/>
    <remap from="imu/data" to="$(var imu_topic)"/>
    <remap from="steering_angle" to="$(var steering_topic)"/>
    <remap from="odom" to="$(var odom_topic)"/>
  </node>
</launch>
