"""
The classified disturbance passed from the classifier to the generator.

In the composed ``reflex_node`` the :class:`DisturbanceReport` goes from
``disturbance_classifier.step`` to ``primitive_generator.step`` in-process; on
the wire it is the labelled ``~/disturbance`` array (``DISTURBANCE_LABELS``).
"""

from dataclasses import dataclass

from hip_reflex.model.lipfm import LipfmState
from hip_reflex.nodes.layouts import (DISTURBANCE_LABELS, KIND_CODES, KIND_NAMES, labelled_array,
                                      LayoutMismatch, read_labelled)
from std_msgs.msg import Float64MultiArray


@dataclass(frozen=True)
class DisturbanceReport:
    """
    One detected push.

    Attributes
    ----------
    stamp : float
        Stamp of the tick that detected it [s].
    state : LipfmState
        The frozen initial state (x0 [m], x_dot0 [m/s], theta0 [rad], theta_dot0 [rad/s]).
    s0 : float
        Stable offset S0 = omega x0 + x_dot0 [m/s].
    case : int
        Table 1 case, 1-8.
    kind : str
        Primitive kind ('STB', 'ATB', 'UTB').
    sign : int
        Sign of the first bang, +1/-1.
    recoverable : bool
        Whether Table 1 and Eq. 13 call it recoverable.
    margin : float
        Capture margin 1 - |S0|/Phi [-].

    """

    stamp: float
    state: LipfmState
    s0: float
    case: int
    kind: str
    sign: int
    recoverable: bool
    margin: float

    def to_msg(self) -> Float64MultiArray:
        """Return the labelled ``~/disturbance`` array."""
        s = self.state
        return labelled_array(DISTURBANCE_LABELS, (
            self.stamp, s.x, s.x_dot, s.theta, s.theta_dot, self.s0, self.case,
            KIND_CODES[self.kind], self.sign, 1.0 if self.recoverable else 0.0, self.margin))

    @classmethod
    def from_msg(cls, msg: Float64MultiArray) -> 'DisturbanceReport':
        """Parse a ``~/disturbance`` array; raise LayoutMismatch if it is not one."""
        v = list(read_labelled(msg, DISTURBANCE_LABELS).values())
        kind = KIND_NAMES.get(int(round(v[7])))
        if kind is None:
            raise LayoutMismatch(f'unknown primitive kind code {v[7]!r}')
        return cls(stamp=v[0], state=LipfmState(v[1], v[2], v[3], v[4]), s0=v[5],
                   case=int(round(v[6])), kind=kind, sign=1 if v[8] >= 0.0 else -1,
                   recoverable=v[9] > 0.5, margin=v[10])
