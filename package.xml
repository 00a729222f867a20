<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tank_slosh_ros</name>
  <version>0.1.0</version>
  <description>
    Real-time rollover monitor for partially filled tank vehicles: liquid sloshing forces,
    load-transfer ratio, time-to-rollover and graded warnings from IMU, steering and speed,
    with bag replay tooling. The physics is a plain Python library (numpy/scipy).
  </description>
  <maintainer email="maintainers@tank-slosh-ros.invalid">tank_slosh_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Runtime: ROS client library and message packages. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- Runtime: the physics library and the bag tools. scikit-fem, triangle, rosbags, mcap
       (with the zstandard and lz4 it brings), orjson, threadpoolctl and dask have no rosdep
       keys in the default rosdistro, and Debian's numba is older than the 0.60 the kernels
       need; rosdep users install them with pip (README). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-ruamel.yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-shapely</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
