"""
What there is to watch of the reflex, as plain shapes: links, CoM, capture point, push, primitive.

ROS-free; :mod:`hip_reflex.nodes.markers` turns a scene into a
``visualization_msgs/MarkerArray``.  Everything is drawn in the stance foot's
frame, the frame of the estimate: origin on the ground below the foot centre
(the contact point of the standing foot sphere), x forward, y left, z up
(docs/conventions.md).  The shapes, each a :class:`Shape` named by what it
shows:

- ``links``: line pairs of the trunk (its axis through the hip, which is at
  the trunk CoM), and of each leg's thigh and shank, from the trunk pitch and
  the joint angles the estimator uses (the legs' average: both legs are drawn
  alike, at ``y = +-hip_half_width``) by the forward kinematics of
  :func:`hip_reflex.model.leg_kinematics.leg_points`;
- ``com``: the whole-robot CoM of the estimate (a sphere);
- ``capture_point``: the LIPFM capture point on the ground,
  ``x + x_dot / omega = S / omega`` (the foot position that would stop the
  CoM; ``S`` is :func:`hip_reflex.model.lipfm.stable_offset`);
- ``push``: for :data:`PUSH_SHOWN_FOR` after the classifier detected a push,
  an arrow ending at the CoM along the push (the sign of ``S0``), of length
  :data:`PUSH_ARROW_SCALE` ``|S0|``;
- ``primitive``: a text over the trunk: who commands (``LQR``; the push's
  Table 1 case, the primitive ``STB``/``ATB``/``UTB``/``PRATT`` with ``T``,
  ``a``, ``b`` and its phase 1/2/3; best effort; stale).

Colours are ``(r, g, b, a)`` in 0..1.
"""

from dataclasses import dataclass
import math
from typing import Optional, Tuple

from hip_reflex.control.command import Command, Mode
from hip_reflex.errors import InvalidInput
from hip_reflex.model.leg_kinematics import leg_points
from hip_reflex.model.robot_model import RobotModel

__all__ = ['COLOURS', 'HIP_HALF_WIDTH', 'PUSH_ARROW_SCALE', 'PUSH_SHOWN_FOR', 'SHAPE_NAMES',
           'SIZES', 'SceneError', 'Shape', 'TRUNK_HEIGHT', 'capture_point_x', 'link_segments',
           'primitive_phase', 'primitive_text', 'scene']

Point = Tuple[float, float, float]

#: Drawn height of the trunk [m] (the simulated trunk's; drawing only, not the model).
TRUNK_HEIGHT = 0.30
#: Lateral offset of each drawn leg from the trunk centre [m] (drawing only).
HIP_HALF_WIDTH = 0.10
#: How long the push arrow stays after the detection [s].
PUSH_SHOWN_FOR = 1.0
#: Push arrow length per |S0| [m per m/s].
PUSH_ARROW_SCALE = 1.0
#: The shapes of a scene, in order (a missing one is not shown this time).
SHAPE_NAMES = ('links', 'com', 'capture_point', 'push', 'primitive')
#: Colour of each shape, (r, g, b, a).
COLOURS = {'links': (0.25, 0.45, 0.8, 1.0), 'com': (0.95, 0.75, 0.1, 1.0),
           'capture_point': (0.2, 0.8, 0.3, 1.0), 'push': (0.9, 0.2, 0.2, 1.0),
           'primitive': (1.0, 1.0, 1.0, 1.0)}
#: Size of each shape [m]: line width, sphere diameter, arrow shaft diameter, text height.
SIZES = {'links': 0.02, 'com': 0.05, 'capture_point': 0.04, 'push': 0.02, 'primitive': 0.05}


class SceneError(InvalidInput):
    """A bad input to the scene (a non-finite estimate, a bad omega); the message names it."""


@dataclass(frozen=True)
class Shape:
    """
    One thing to draw.

    Attributes
    ----------
    name : str
        One of :data:`SHAPE_NAMES`.
    kind : str
        ``'lines'`` (``points`` in pairs), ``'sphere'`` (one centre),
        ``'arrow'`` (tail, head) or ``'text'`` (its position).
    points : tuple of (x, y, z)
        In the stance foot's frame [m].
    colour : tuple of 4 float
        ``(r, g, b, a)``.
    size : float
        Line width, sphere diameter, arrow shaft diameter or text height [m].
    text : str
        The text of a ``'text'`` shape.

    """

    name: str
    kind: str
    points: Tuple[Point, ...]
    colour: Tuple[float, float, float, float]
    size: float
    text: str = ''


def link_segments(model: RobotModel, theta: float, q_hip: float, q_knee: float,
                  trunk_height: float = TRUNK_HEIGHT,
                  hip_half_width: float = HIP_HALF_WIDTH) -> Tuple[Point, ...]:
    """
    Return the end points of the trunk, thighs and shanks, in pairs [m].

    Order: trunk bottom, trunk top; then for the left (``+y``) and the right
    leg: hip, knee, knee, foot centre.  The foot centre is at
    ``(0, +-hip_half_width, foot_radius)``.
    """
    legs = leg_points(model, theta, q_hip, q_knee)  # relative to the hip
    hip_x, hip_z = -legs.foot_x, model.foot_radius - legs.foot_z
    half_x, half_z = 0.5 * trunk_height * math.sin(theta), 0.5 * trunk_height * math.cos(theta)
    points = [(hip_x - half_x, 0.0, hip_z - half_z), (hip_x + half_x, 0.0, hip_z + half_z)]
    for y in (hip_half_width, -hip_half_width):
        knee = (hip_x + legs.knee_x, y, hip_z + legs.knee_z)
        points += [(hip_x, y, hip_z), knee, knee, (0.0, y, model.foot_radius)]
    return tuple(points)


def capture_point_x(x: float, x_dot: float, omega: float) -> float:
    """Return the LIPFM capture point ``x + x_dot / omega`` relative to the foot [m]."""
    if not (math.isfinite(omega) and omega > 0.0):
        raise SceneError(f'omega must be finite and > 0, got {omega!r}')
    return x + x_dot / omega


def primitive_phase(command: Command) -> Optional[int]:
    """
    Return the phase (1, 2 or 3) of the primitive a command follows, or None.

    Phase 1 before ``a T``, 2 before ``b T``, 3 until ``T`` (after its
    start, at the command's stamp).
    """
    primitive = command.primitive
    if command.mode is not Mode.PRIMITIVE or primitive is None \
            or command.primitive_start is None:
        return None
    elapsed = command.stamp - command.primitive_start
    t_a, t_b, _ = primitive.switch_times()
    return 1 if elapsed < t_a else 2 if elapsed < t_b else 3


def primitive_text(command: Optional[Command], case: Optional[int] = None) -> str:
    """
    Return the text of who commands: ``LQR``, the primitive and its phase, ...

    Parameters
    ----------
    command : Command or None
        The Commander's command of the last tick (None: nothing yet).
    case : int, optional
        The Table 1 case of the push being followed.

    """
    if command is None:
        return 'waiting for sensors'
    if command.mode is Mode.STANDING:
        return 'LQR'
    if command.mode is Mode.STALE:
        return 'STALE: safe command'
    if command.mode is Mode.UNRECOVERABLE:
        return 'best effort: step required'
    primitive = command.primitive
    label = '' if case is None else f'case {case} '
    if primitive is None:
        return f'{label}primitive'
    phase = primitive_phase(command)
    return (f'{label}{primitive.kind} T={primitive.T:.3f} s a={primitive.a:.3f} '
            f'b={primitive.b:.3f} phase {phase}')


def scene(model: RobotModel, omega: float, estimate, command: Optional[Command] = None,
          report=None) -> Tuple[Shape, ...]:
    """
    Return the shapes to draw for the latest estimate, command and push.

    Parameters
    ----------
    model : RobotModel
        The robot (lengths, foot radius).
    omega : float
        The LIPFM's sqrt(g / z0) [1/s] (for the capture point).
    estimate : hip_reflex.estimation.samples.EstimatedState or None
        The latest estimate; None: only the text.
    command : Command, optional
        The Commander's command of the last tick.
    report : optional
        The classifier's last detected push (``stamp`` [s], ``s0`` [m/s],
        ``case``); shown for :data:`PUSH_SHOWN_FOR` after its stamp.

    Raises
    ------
    SceneError
        If the estimate is not finite or omega is not positive.

    """
    case = None if report is None or command is None or command.mode is Mode.STANDING \
        else report.case
    text_shape = Shape('primitive', 'text', ((0.0, 0.0, model.com_height + TRUNK_HEIGHT),),
                       COLOURS['primitive'], SIZES['primitive'], primitive_text(command, case))
    if estimate is None:
        return (text_shape,)
    values = (estimate.x, estimate.x_dot, estimate.theta, estimate.z, estimate.q_hip,
              estimate.q_knee)
    if not all(math.isfinite(v) for v in values):
        raise SceneError(f'the estimate must be finite, got {estimate!r}')
    links = link_segments(model, estimate.theta, estimate.q_hip, estimate.q_knee)
    com = (estimate.x, 0.0, estimate.z)
    shapes = [Shape('links', 'lines', links, COLOURS['links'], SIZES['links']),
              Shape('com', 'sphere', (com,), COLOURS['com'], SIZES['com']),
              Shape('capture_point', 'sphere',
                    ((capture_point_x(estimate.x, estimate.x_dot, omega), 0.0, 0.0),),
                    COLOURS['capture_point'], SIZES['capture_point'])]
    if report is not None and 0.0 <= estimate.stamp - report.stamp <= PUSH_SHOWN_FOR:
        length = PUSH_ARROW_SCALE * report.s0
        shapes.append(Shape('push', 'arrow', ((com[0] - length, 0.0, com[2]), com),
                            COLOURS['push'], SIZES['push']))
    top = links[1]
    shapes.append(Shape('primitive', 'text', ((top[0], 0.0, top[2] + 0.1),),
                        text_shape.colour, text_shape.size, text_shape.text))
    return tuple(shapes)
