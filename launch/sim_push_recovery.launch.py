"""
Launch the simulated biped (``sim_bridge``) and the reflex (``reflex_node``).

The reflex runs on the simulator's ``/clock`` (``use_sim_time``).  Push the
robot with, e.g., ``ros2 topic pub --once /sim_bridge/impulse
geometry_msgs/msg/TwistStamped '{twist: {linear: {x: 0.2}}}'``.

``namespace:=robot1`` puts both processes, their topics and their clock
under ``/robot1`` (every topic is relative, the YAML sections match any
namespace, and ``/clock`` is remapped to the robot's own ``clock``), so that
several simulated robots share one graph.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Return sim_bridge (config/sim.yaml) and reflex_node (config/reflex.yaml)."""
    config = os.path.join(get_package_share_directory('hip_reflex'), 'config')
    mode = DeclareLaunchArgument('mode', default_value='realtime',
                                 description="sim_bridge mode: 'realtime' or 'lockstep'")
    gui = DeclareLaunchArgument('gui', default_value='false',
                                description='open the PyBullet GUI')
    namespace = DeclareLaunchArgument('namespace', default_value='',
                                      description='namespace of this robot (e.g. robot1)')
    # The simulator publishes its clock relative to its namespace; the reflex listens there.
    clock = [('/clock', 'clock')]
    sim = Node(package='hip_reflex', executable='sim_bridge', output='screen',
               namespace=LaunchConfiguration('namespace'),
               parameters=[os.path.join(config, 'sim.yaml'),
                           {'mode': LaunchConfiguration('mode'),
                            'gui': LaunchConfiguration('gui')}])
    reflex = Node(package='hip_reflex', executable='reflex_node', output='screen',
                  namespace=LaunchConfiguration('namespace'), remappings=clock,
                  parameters=[os.path.join(config, 'reflex.yaml'), {'use_sim_time': True}])
    return LaunchDescription([mode, gui, namespace, sim, reflex])
