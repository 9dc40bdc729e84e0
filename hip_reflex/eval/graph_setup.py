"""
What the demo graph is: its topics, the reflex nodes, the fall limits, its options and errors.

:data:`GRAPH_TOPICS` are the interface topics the demo records (with the
reflex nodes' own outputs under :data:`REFLEX_PREFIXES`),
:class:`GraphOptions` says how an episode runs, and :class:`GraphError` /
:class:`VariantNotApplicable` say why one did not.
"""

from dataclasses import dataclass

from hip_reflex.errors import HipReflexError
from sim_bridge.config import FALL_COM_HEIGHT, FALL_PITCH_LIMIT

#: The interface topics with their types (the service /sim_bridge/reset is not a topic).
GRAPH_TOPICS = (
    ('/joint_states', 'sensor_msgs/msg/JointState'),
    ('/imu/data', 'sensor_msgs/msg/Imu'),
    ('/effort_controller/commands', 'std_msgs/msg/Float64MultiArray'),
    ('/clock', 'rosgraph_msgs/msg/Clock'),
    ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray'),
    ('/push', 'geometry_msgs/msg/WrenchStamped'),
    ('/sim_bridge/impulse', 'geometry_msgs/msg/TwistStamped'),
    ('/sim_bridge/ground_truth', 'nav_msgs/msg/Odometry'),
    ('/sim_bridge/foot', 'geometry_msgs/msg/PointStamped'),
    ('/robot_description', 'std_msgs/msg/String'),
    ('/markers', 'visualization_msgs/msg/MarkerArray'),
)
#: Namespaces of the reflex nodes' own outputs (recorded as discovered).
REFLEX_PREFIXES = ('/reflex_node/', '/disturbance_classifier/', '/primitive_generator/',
                   '/lqr_fallback/')
REFLEX_NODES = ('reflex_node', 'disturbance_classifier', 'primitive_generator',
                'lqr_fallback')
#: Ground truth beyond these means fallen: the simulated biped's own limits.
FALL_PITCH = FALL_PITCH_LIMIT  # [rad]
FALL_HEIGHT = FALL_COM_HEIGHT  # [m]
#: Standing time under the reflex before the push [s of sim time] (the user's protocol).
STAND = 3.0


class GraphError(HipReflexError, RuntimeError):
    """The graph did not come up or did not run (the message says what was seen)."""


class VariantNotApplicable(GraphError):
    """The running reflex_node does not offer this controller variant."""


@dataclass(frozen=True)
class GraphOptions:
    """
    How to run the graph.

    Attributes
    ----------
    duration : float
        Simulated time after the push [s].
    wall_limit : float
        Longest wall-clock time of one episode [s].
    launch : {'subprocess', 'inprocess'}
        Installed executables as processes, or nodes in this process.
    gui : bool
        Open the PyBullet GUI in the bridge.
    sensor_timeout : float
        The reflex's (wall-clock) sensor timeout: generous on a loaded machine [s].
    mode : {'lockstep', 'realtime'}
        The simulator's mode (lockstep: deterministic, the default of the demo).
    protocol : {'push', 'reset'}
        ``'push'``: stand, then push while running (impulse); ``'reset'``: the
        push as the reset perturbation (a cold start; the paper's ATB pitch
        always is).

    """

    duration: float = 4.0
    wall_limit: float = 60.0
    launch: str = 'subprocess'
    gui: bool = False
    sensor_timeout: float = 0.5
    mode: str = 'lockstep'
    protocol: str = 'push'
