"""
The exceptions of hip_reflex: bad input versus control outcomes.

Two kinds, under one base :class:`HipReflexError`:

- :class:`InvalidInput` (also a :class:`ValueError`): something the caller
  passed is wrong: a parameter, a state, a message, a file, a setting.  The
  message names the value.  Every module's own input errors subclass it
  (``InvalidParameter``, ``InvalidState``, ``InvalidRobotModel``,
  ``ParameterRejected``, ``BagError``, ...).
- :class:`ControlOutcome`: a normal result of control that the caller must
  handle, not a bug and not bad input; :class:`UnrecoverableDisturbance`
  (no primitive restores this push: a step is needed).  It is *not* a
  ``ValueError``, so ``except ValueError`` never swallows it.

"""

__all__ = ['ControlOutcome', 'HipReflexError', 'InvalidInput', 'InvalidParameter',
           'InvalidState', 'UnrecoverableDisturbance']


class HipReflexError(Exception):
    """Base of every exception hip_reflex raises on purpose."""


class InvalidInput(HipReflexError, ValueError):
    """Bad input: a value the caller passed is malformed, non-finite or out of range."""


class InvalidParameter(InvalidInput):
    """A model or solver parameter is missing, non-finite, out of range or of the wrong type."""


class InvalidState(InvalidInput):
    """A LIPFM state (or an array of states) is non-finite or malformed."""


class ControlOutcome(HipReflexError):
    """A normal outcome of control that the caller handles (not bad input, not a bug)."""


class UnrecoverableDisturbance(ControlOutcome):
    """
    No admissible hip-torque primitive restores balance and posture.

    Parameters
    ----------
    message : str
        Human-readable explanation, naming the numbers.
    reason : str
        One of :data:`REASONS`:

        ``'capture_limit'``
            ``|S0| >= Phi`` (paper Eq. 13); ``value = |S0|``, ``limit = Phi`` [m/s].
        ``'duration_limit'``
            no root of ``S(T) = 0`` on the feasible set ``[T_min, T_max]``
            (the posture needs longer than ``T_max`` or the push is so close to
            ``Phi`` that the primitive would last longer); ``value`` is the
            duration needed (``inf`` if it exceeds ``T_max``) and ``limit =
            T_max`` [s].
        ``'pitch_limit'``
            peak ``|theta(t)|`` along the primitive exceeds ``theta_max``;
            ``value`` = peak, ``limit`` = ``theta_max`` [rad].
        ``'friction_limit'``
            peak ``|F_x| / (m g)`` along the primitive exceeds ``mu``;
            ``value`` = peak ratio, ``limit`` = ``mu`` [-].
    value : float
        The offending quantity (units as above).
    limit : float
        The bound it violates (same units).
    margin : float
        Capture margin ``1 - |S0| / Phi`` of the state (negative beyond Eq. 13).

    Attributes
    ----------
    reason, value, limit, margin : as above
    amount : float
        ``value - limit``: by how much the bound is exceeded.

    """

    REASONS = ('capture_limit', 'duration_limit', 'pitch_limit', 'friction_limit')

    def __init__(self, message, reason, value, limit, margin):
        if reason not in self.REASONS:
            raise ValueError(f'unknown reason {reason!r}; expected one of {self.REASONS}')
        super().__init__(message)
        self.reason = reason
        self.value = float(value)
        self.limit = float(limit)
        self.margin = float(margin)

    @property
    def amount(self):
        """By how much the bound is exceeded (``value - limit``)."""
        return self.value - self.limit
