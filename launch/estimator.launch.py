"""Launch the tire_traction estimator (ROS 2 Jazzy launch API).

    ros2 launch tire_traction estimator.launch.py
    ros2 launch tire_traction estimator.launch.py namespace:=tractor1 \
        params_file:=/path/to/my_field.yaml log_dir:=/data/logs use_sim_time:=true

Arguments: ``namespace`` (the node's namespace; its input topics are relative, so they are
resolved in it: /tractor1/wheel_speed ...), ``params_file`` (a ROS 2 params YAML: model and
node parameters; default the bundled config/u650_sandy_loam.yaml), ``log_dir`` (where each run
creates its MCAP log directory), ``use_sim_time``.  ``ros2 launch`` stops the node with
SIGINT, then SIGTERM: both close the log cleanly (docs/node.md "Stopping").
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    share = get_package_share_directory('tire_traction')
    default_params = os.path.join(share, 'config', 'u650_sandy_loam.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the node and of its input topics'),
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS 2 params YAML (model and node parameters)'),
        DeclareLaunchArgument('log_dir', default_value='tire_traction_logs',
                              description='directory of the MCAP logs (one per run)'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='follow /clock (a bag played with --clock)'),
        Node(
            package='tire_traction',
            executable='estimator',
            name='tire_traction_estimator',
            namespace=LaunchConfiguration('namespace'),
            parameters=[LaunchConfiguration('params_file'),
                        {'log_dir': ParameterValue(LaunchConfiguration('log_dir'),
                                                   value_type=str),
                         'use_sim_time': ParameterValue(LaunchConfiguration('use_sim_time'),
                                                        value_type=bool)}],
            output='screen',
            emulate_tty=True,
        ),
    ])
