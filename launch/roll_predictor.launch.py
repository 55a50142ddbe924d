"""Launch the roll_predictor node with its parameter files.

    ros2 launch roll_predictor roll_predictor.launch.py
    ros2 launch roll_predictor roll_predictor.launch.py vehicle:=paper_unloaded use_sim_time:=true
    ros2 launch roll_predictor roll_predictor.launch.py vehicle_file:=/path/my_truck.yaml \\
        imu_topic:=/sensors/imu namespace:=truck1

Arguments (``ros2 launch roll_predictor roll_predictor.launch.py --show-args`` lists them):
``params_file`` (default: the package's config/roll_predictor.yaml, loaded first),
``vehicle`` (paper_loaded or paper_unloaded: the package's config/<vehicle>.yaml) or
``vehicle_file`` (any vehicle params YAML, e.g. written by ``roll-predictor identify``; loaded
second, overrides), ``use_sim_time`` (true when replaying a bag with ``--clock``),
``namespace`` and the input topics ``imu_topic``, ``steering_topic``, ``speed_topic`` (relative
names resolve in the namespace).

Default ``vehicle_file`` is a list of strings and substitutions, concatenated by launch (no
nested list in a ``PathJoinSubstitution``, which launch 3.4 rejects).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

#: (launch argument, the node's input topic).
INPUTS = (('imu_topic', 'imu/data'), ('steering_topic', 'vehicle/steering_angle'),
          ('speed_topic', 'vehicle/speed'))


def generate_launch_description():
    """Build the launch description (one node, two parameter files, use_sim_time, inputs)."""
    config = os.path.join(get_package_share_directory('roll_predictor'), 'config')
    vehicle = LaunchConfiguration('vehicle')
    arguments = [
        DeclareLaunchArgument('params_file',
                              default_value=os.path.join(config, 'roll_predictor.yaml'),
                              description='node parameters (loaded first)'),
        DeclareLaunchArgument('vehicle', default_value='paper_loaded',
                              description='vehicle config of the package: paper_loaded or '
                                          'paper_unloaded (used when vehicle_file is not given)'),
        DeclareLaunchArgument('vehicle_file',
                              default_value=[config + os.sep, vehicle, '.yaml'],
                              description='vehicle params YAML (default: the package\'s '
                                          'config/<vehicle>.yaml); loaded second, overrides '
                                          'params_file'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='use /clock (bag replay)'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the node and its relative topics'),
    ] + [DeclareLaunchArgument(arg, default_value=topic, description=f'topic the node reads as {topic}')
         for arg, topic in INPUTS]
    return LaunchDescription(arguments + [
        Node(
            package='roll_predictor',
            executable='roll_predictor_node',
            name='roll_predictor',
            namespace=LaunchConfiguration('namespace'),
            output='screen',
            parameters=[LaunchConfiguration('params_file'), LaunchConfiguration('vehicle_file'),
                        {'use_sim_time': LaunchConfiguration('use_sim_time')}],
            remappings=[(topic, LaunchConfiguration(arg)) for arg, topic in INPUTS],
        ),
    ])
