"""
The bang-bang-bang hip-torque primitive (paper Eqs. 9, 14, 18, 32; docs/paper_notes.md).

::

    tau(t) =  sign * tau_max   on [0, aT)
             -sign * tau_max   on [aT, bT)
              sign * tau_max   on [bT, T)
              0                otherwise (t < 0 or t >= T)

with ``0 <= a <= b <= 1``.  STB is ``a = 1/4, b = 3/4`` (Eq. 14); the Pratt
single bang (Eq. 9) is ``a = b = 1`` (one segment of ``sign * tau_max``).

"""

from dataclasses import dataclass

from hip_reflex import _checks
from hip_reflex.errors import InvalidParameter
import numpy as np

__all__ = ['KINDS', 'Primitive', 'mean_torque']

#: Primitive kinds: the paper's three bang-bang-bang primitives and Pratt's single bang.
KINDS = ('STB', 'ATB', 'UTB', 'PRATT')


@dataclass(frozen=True)
class Primitive:
    """
    A hip-torque primitive.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    sign : int
        Sign of the first segment's torque, +1 or -1 (the paper's ``sgn``).
    T : float
        Duration [s], ``>= 0``.
    a, b : float
        Switching fractions, ``0 <= a <= b <= 1``: the torque flips at ``a T``
        and ``b T``.
    tau_max : float
        Torque magnitude [N m], ``> 0``.

    Raises
    ------
    InvalidParameter
        If a field is malformed or out of range (the message names it).

    """

    kind: str
    sign: int
    T: float  # [s]
    a: float  # [-]
    b: float  # [-]
    tau_max: float  # [N m]

    def __post_init__(self):
        if self.kind not in KINDS:
            raise InvalidParameter(f'kind must be one of {KINDS}, got {self.kind!r}')
        if isinstance(self.sign, bool) or self.sign not in (1, -1):
            raise InvalidParameter(f'sign must be +1 or -1, got {self.sign!r}')
        object.__setattr__(self, 'sign', int(self.sign))
        object.__setattr__(self, 'T', _checks.real('T', self.T, InvalidParameter,
                                                   nonnegative=True))
        a = _checks.real('a', self.a, InvalidParameter)
        b = _checks.real('b', self.b, InvalidParameter)
        if not 0.0 <= a <= b <= 1.0:
            raise InvalidParameter(f'switching fractions need 0 <= a <= b <= 1, got a={a!r}, '
                                   f'b={b!r}')
        object.__setattr__(self, 'a', a)
        object.__setattr__(self, 'b', b)
        object.__setattr__(self, 'tau_max', _checks.real('tau_max', self.tau_max,
                                                         InvalidParameter, positive=True))

    @classmethod
    def _trusted(cls, kind, sign, T, a, b, tau_max):
        """Build without validation (the solver's hot path; values already checked)."""
        prim = object.__new__(cls)
        object.__setattr__(prim, 'kind', kind)
        object.__setattr__(prim, 'sign', sign)
        object.__setattr__(prim, 'T', T)
        object.__setattr__(prim, 'a', a)
        object.__setattr__(prim, 'b', b)
        object.__setattr__(prim, 'tau_max', tau_max)
        return prim

    def switch_times(self):
        """Return the switching instants ``(a T, b T, T)`` [s]."""
        return (self.a * self.T, self.b * self.T, self.T)

    def segments(self):
        """
        Return the three constant-torque pieces as ``((duration, tau), ...)``.

        Durations are ``(a T, (b - a) T, (1 - b) T)`` [s] (some may be 0) and
        torques ``(sign, -sign, sign) * tau_max`` [N m].

        """
        t1, t2, t3 = self.switch_times()
        tau = self.sign * self.tau_max
        return ((t1, tau), (t2 - t1, -tau), (t3 - t2, tau))

    def torque(self, t):
        """
        Hip torque [N m] at time(s) ``t`` [s] since the primitive started.

        Parameters
        ----------
        t : float or array_like of float
            Time(s); outside ``[0, T)`` the torque is zero.

        Returns
        -------
        float or numpy.ndarray
            A float for scalar ``t``, else an array of ``t``'s shape.

        """
        t_a, t_b, t_end = self.switch_times()
        tau = self.sign * self.tau_max
        if np.ndim(t) == 0 and not isinstance(t, np.ndarray):
            t = _checks.real('t', t, InvalidParameter)
            if t < 0.0 or t >= t_end:
                return 0.0
            if t < t_a or t >= t_b:
                return tau
            return -tau
        times = _checks.finite_array('t', t, InvalidParameter)
        inside = (times >= 0.0) & (times < t_end)
        middle = (times >= t_a) & (times < t_b)
        return np.where(inside, np.where(middle, -tau, tau), 0.0)

    @property
    def is_posture_restoring(self):
        """Whether the primitive also restores the upright posture (all but PRATT)."""
        return self.kind != 'PRATT'


def mean_torque(profile, t0: float, t1: float) -> float:
    """
    Return the mean hip torque [N m] of a torque profile over ``[t0, t1]`` [s].

    ``(1 / (t1 - t0)) * integral of tau(t) dt`` (zero outside the profile),
    exact for a piecewise-constant profile: a :class:`Primitive` (paper Eq. 9)
    or anything with the same ``segments()`` and ``torque(t)`` (a remainder's
    :class:`~hip_reflex.planning.remainder.FinalProfile`).  It is the torque a
    controller holding one value for the tick ``[t0, t1]`` commands to deliver
    the profile's impulse.  ``t1 <= t0`` gives the torque at ``t0``.
    """
    if not t1 > t0:
        return float(profile.torque(t0))
    total = 0.0
    start = 0.0
    for duration, tau in profile.segments():
        end = start + duration
        lo = start if start > t0 else t0
        hi = end if end < t1 else t1
        if hi > lo:
            total += tau * (hi - lo)
        start = end
    return total / (t1 - t0)
