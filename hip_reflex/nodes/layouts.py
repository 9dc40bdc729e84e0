"""
Layouts of the reflex nodes' own std_msgs/Float64MultiArray outputs.

Each array is one-dimensional; ``layout.dim`` lists one
``MultiArrayDimension`` per entry whose ``label`` names the entry with its
unit, ``size`` = 1 and ``stride`` = 1, so ``data[i]`` is labelled by
``layout.dim[i].label`` (self-describing in a bag or ``ros2 topic echo``).
The labels below are the contract documented in ``docs/nodes.md``.
"""

from typing import Dict, Sequence

from hip_reflex.errors import InvalidInput
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

#: ``disturbance_classifier/state``: the estimated LIPFM state every tick.
STATE_LABELS = ('stamp [s]', 'x [m]', 'x_dot [m/s]', 'theta [rad]', 'theta_dot [rad/s]',
                'z [m]', 'S [m/s]')
#: ``disturbance_classifier/disturbance``: once per detected push.
DISTURBANCE_LABELS = ('stamp [s]', 'x0 [m]', 'x_dot0 [m/s]', 'theta0 [rad]',
                      'theta_dot0 [rad/s]', 'S0 [m/s]', 'case [1-8]',
                      'kind [1=STB 2=ATB 3=UTB 4=PRATT]', 'sign [+1/-1]',
                      'recoverable [1/0]', 'margin [1-|S0|/Phi]')
#: Primitive kinds and their codes in the disturbance array.
KIND_CODES: Dict[str, int] = {'STB': 1, 'ATB': 2, 'UTB': 3, 'PRATT': 4}
KIND_NAMES: Dict[int, str] = {code: name for name, code in KIND_CODES.items()}


class LayoutMismatch(InvalidInput):
    """A labelled array does not have the expected labels or length."""


def labelled_array(labels: Sequence[str], values: Sequence[float]) -> Float64MultiArray:
    """Return a Float64MultiArray whose ``layout.dim[i].label`` names ``data[i]``."""
    if len(labels) != len(values):
        raise LayoutMismatch(f'{len(values)} values for {len(labels)} labels')
    layout = MultiArrayLayout(
        dim=[MultiArrayDimension(label=label, size=1, stride=1) for label in labels],
        data_offset=0)
    return Float64MultiArray(layout=layout, data=[float(v) for v in values])


class LabelledArray:
    """
    A reusable labelled Float64MultiArray (the layout is built once).

    ``fill(values)`` returns the same message with new data: for topics
    published every tick, where building 7 ``MultiArrayDimension`` messages
    would cost more than the rest of the publication.
    """

    def __init__(self, labels: Sequence[str]):
        self._msg = labelled_array(labels, [0.0] * len(labels))
        self._size = len(labels)

    def fill(self, values: Sequence[float]) -> Float64MultiArray:
        """Return the message holding ``values`` (as many as labels)."""
        if len(values) != self._size:
            raise LayoutMismatch(f'{len(values)} values for {self._size} labels')
        self._msg.data = [float(v) for v in values]
        return self._msg


def read_labelled(msg: Float64MultiArray, labels: Sequence[str]) -> Dict[str, float]:
    """
    Return ``{label: value}`` after checking the layout is ``labels``.

    Raises
    ------
    LayoutMismatch
        If the labels or the number of values differ.

    """
    got = tuple(d.label for d in msg.layout.dim)
    if got != tuple(labels) or len(msg.data) != len(labels):
        raise LayoutMismatch(
            f'expected labels {tuple(labels)} with as many values, got {got} and '
            f'{len(msg.data)} values')
    return dict(zip(labels, (float(v) for v in msg.data)))
