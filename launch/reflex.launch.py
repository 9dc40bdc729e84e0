"""
Launch the composed reflex (``reflex_node``) with ``config/reflex.yaml``.

Topic remappings are launch arguments, for dropping the reflex into a
ros2_control robot, e.g.::

    ros2 launch hip_reflex reflex.launch.py commands_topic:=/my_controller/commands
        imu_topic:=/imu_sensor_broadcaster/imu   (one line)
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# (launch argument, default, description); the topics the reflex uses, relative to its
# namespace (included under a PushRosNamespace, the defaults follow the robot's namespace).
ARGUMENTS = (
    ('joint_states_topic', 'joint_states', 'sensor_msgs/JointState input'),
    ('imu_topic', 'imu/data', 'sensor_msgs/Imu input'),
    ('commands_topic', 'effort_controller/commands', 'std_msgs/Float64MultiArray output'),
    ('use_sim_time', 'false', 'use /clock (true with the simulator)'),
)


def generate_launch_description():
    """Return reflex_node with the package's parameters and remappable topics."""
    params = os.path.join(get_package_share_directory('hip_reflex'), 'config', 'reflex.yaml')
    arguments = [DeclareLaunchArgument(name, default_value=default, description=text)
                 for name, default, text in ARGUMENTS]
    arguments.append(DeclareLaunchArgument('params_file', default_value=params,
                                           description='reflex parameters (YAML)'))
    reflex = Node(
        package='hip_reflex', executable='reflex_node', output='screen',
        parameters=[LaunchConfiguration('params_file'),
                    {'use_sim_time': LaunchConfiguration('use_sim_time')}],
        remappings=[('joint_states', LaunchConfiguration('joint_states_topic')),
                    ('imu/data', LaunchConfiguration('imu_topic')),
                    ('effort_controller/commands', LaunchConfiguration('commands_topic'))])
    return LaunchDescription(arguments + [reflex])
