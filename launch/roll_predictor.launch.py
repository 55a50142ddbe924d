"""Launch the roll_predictor node with its parameter files.

    ros2 launch roll_predictor roll_predictor.launch.py
    ros2 launch roll_predictor roll_predictor.launch.py vehicle:=paper_unloaded use_sim_time:=true

Arguments: ``params_file`` (default: the package's config/roll_predictor.yaml), ``vehicle``
(a config/<vehicle>.yaml of the package loaded after it: paper_loaded or paper_unloaded),
``use_sim_time`` (true when replaying a bag with ``--clock``) and ``namespace``. Inputs are
remapped with the usual ``remappings`` of a launch_ros Node (edit below or include this file).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node


def generate_launch_description():
    """Build the launch description (one node, two parameter files, use_sim_time)."""
    config = os.path.join(get_package_share_directory('roll_predictor'), 'config')
    params_file = LaunchConfiguration('params_file')
    vehicle = LaunchConfiguration('vehicle')
    use_sim_time = LaunchConfiguration('use_sim_time')
    vehicle_file = PathJoinSubstitution([config, [vehicle, '.yaml']])
    return LaunchDescription([
        DeclareLaunchArgument('params_file',
                              default_value=os.path.join(config, 'roll_predictor.yaml'),
                              description='node parameters (loaded first)'),
        DeclareLaunchArgument('vehicle', default_value='paper_loaded',
                              description='vehicle config of the package: paper_loaded or '
                                          'paper_unloaded (loaded second, overrides)'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='use /clock (bag replay)'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the node and its relative topics'),
        Node(
            package='roll_predictor',
            executable='roll_predictor_node',
            name='roll_predictor',
            namespace=LaunchConfiguration('namespace'),
            output='screen',
            parameters=[params_file, vehicle_file, {'use_sim_time': use_sim_time}],
            remappings=[
                ('imu/data', 'imu/data'),
                ('vehicle/steering_angle', 'vehicle/steering_angle'),
                ('vehicle/speed', 'vehicle/speed'),
            ],
        ),
    ])
