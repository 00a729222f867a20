"""Launch the rollover monitor: ``ros2 launch tank_slosh_ros monitor.launch.py``.

Arguments (``name:=value``):

- ``params_file``: the vehicle's ROS 2 parameter file (default: the shipped
  ``tank_semitrailer.yaml``);
- ``namespace``: the node's namespace (default: none);
- ``use_sim_time``: run on ``/clock`` (default ``false``);
- ``imu_topic``, ``steering_topic``, ``odom_topic``: where the inputs come from (defaults: the
  node's own names, ``imu/data``, ``steering_angle``, ``odom``);
- ``log_level``: ``debug``, ``info``, ``warn``, ``error`` (default ``info``);
- ``lifecycle``: run the managed (lifecycle) node, brought up through
  ``<node>/change_state`` (default ``false``: a plain node, active at once);
- ``autostart``: with ``lifecycle``, configure and activate at once instead of waiting for a
  lifecycle manager (default ``true``).

The node is the executable ``monitor`` of the package (``tank-slosh monitor``); the XML twin
``monitor.launch.xml`` takes the same arguments.  ``test/test_launch.py`` checks that both
declare these with these defaults, and runs the command line they build.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from launch import LaunchDescription


def generate_launch_description():
    """The monitor node with the arguments of the module docstring."""
    share = get_package_share_directory('tank_slosh_ros')
    return LaunchDescription([
        DeclareLaunchArgument(
            'params_file', default_value=os.path.join(share, 'config', 'tank_semitrailer.yaml'),
            description="the vehicle's ROS 2 parameter file"),
        DeclareLaunchArgument('namespace', default_value='',
                              description="the node's namespace"),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='run on /clock'),
        DeclareLaunchArgument('imu_topic', default_value='imu/data',
                              description='sensor_msgs/Imu input'),
        DeclareLaunchArgument('steering_topic', default_value='steering_angle',
                              description='steering input (std_msgs/Float64 or JointState)'),
        DeclareLaunchArgument('odom_topic', default_value='odom',
                              description='speed input (nav_msgs/Odometry or TwistStamped)'),
        DeclareLaunchArgument('log_level', default_value='info',
                              description='debug, info, warn or error'),
        DeclareLaunchArgument('lifecycle', default_value='false',
                              description='run the managed (lifecycle) node'),
        DeclareLaunchArgument('autostart', default_value='true',
                              description='with lifecycle: configure and activate at once'),
        Node(
            package='tank_slosh_ros',
            executable='monitor',
            name='tank_slosh_monitor',
            namespace=LaunchConfiguration('namespace'),
            output='screen',
            parameters=[LaunchConfiguration('params_file'),
                        {'use_sim_time': ParameterValue(LaunchConfiguration('use_sim_time'),
                                                        value_type=bool)}],
            remappings=[('imu/data', LaunchConfiguration('imu_topic')),
                        ('steering_angle', LaunchConfiguration('steering_topic')),
                        ('odom', LaunchConfiguration('odom_topic'))],
            arguments=['--lifecycle', LaunchConfiguration('lifecycle'),
                       '--autostart', LaunchConfiguration('autostart'),
                       '--ros-args', '--log-level', LaunchConfiguration('log_level')],
        ),
    ])
