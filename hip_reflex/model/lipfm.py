"""
The linear inverted pendulum plus flywheel model (LIPFM), paper section 3.

Model (paper Eqs. 3-4, docs/paper_notes.md), hip torque ``tau`` [N m] on the trunk::

    x_ddot = omega**2 * x - tau / (m * z0)        omega = sqrt(g / z0)
    theta_ddot = tau / J

Stable offset (paper Eq. 6) ``S = omega * x + x_dot`` obeys
``S_dot = omega * S - tau / (m z0)``; the complementary coordinate
``D = omega * x - x_dot`` obeys ``D_dot = -omega * D + tau / (m z0)``.
Under a constant torque both have exact exponential solutions, which
:func:`advance_constant_torque` uses (S is propagated directly, without the
cancellation of ``omega x + x_dot`` computed from cosh/sinh terms).
:func:`lipfm_matrices` gives the same model as ``s_dot = A s + B tau`` and
:func:`discretise` its zero-order hold, for the LQR and the linear programmes.

"""

from dataclasses import dataclass, field
import math
from typing import Sequence, Union

from hip_reflex import _checks
from hip_reflex.errors import InvalidParameter, InvalidState
import numpy as np
from scipy.signal import cont2discrete

__all__ = ['LipfmParams', 'LipfmState', 'advance_constant_torque', 'as_state', 'discretise',
           'lipfm_matrices', 'propagate', 'stable_offset']

#: ``omega * dt`` above which ``exp`` would overflow a float.
_MAX_EXPONENT = 700.0


@dataclass(frozen=True)
class LipfmParams:
    """
    Physical parameters of the LIPFM.

    Parameters
    ----------
    mass : float
        Total mass ``m`` [kg].
    com_height : float
        Constant CoM height ``z0`` [m].
    inertia : float
        Trunk pitch inertia ``J`` about the CoM [kg m^2].
    tau_max : float
        Hip torque limit ``tau_max`` [N m] (total of both hips).
    gravity : float, optional
        Gravitational acceleration ``g`` [m/s^2], default 9.81.

    Raises
    ------
    InvalidParameter
        If a value is not a finite real number > 0 (the message names it).

    """

    mass: float  # [kg]
    com_height: float  # [m]
    inertia: float  # [kg m^2]
    tau_max: float  # [N m]
    gravity: float = 9.81  # [m/s^2]
    _omega: float = field(init=False, repr=False, compare=False)
    _phi: float = field(init=False, repr=False, compare=False)
    _sigma: float = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        for name in ('mass', 'com_height', 'inertia', 'tau_max', 'gravity'):
            value = _checks.real(name, getattr(self, name), InvalidParameter, positive=True)
            object.__setattr__(self, name, value)
        omega = math.sqrt(self.gravity / self.com_height)
        object.__setattr__(self, '_omega', omega)
        object.__setattr__(self, '_phi', self.tau_max / (self.mass * self.com_height * omega))
        object.__setattr__(self, '_sigma', self.tau_max / self.inertia)

    @property
    def omega(self):
        """Natural frequency ``omega = sqrt(g / z0)`` [1/s]."""
        return self._omega

    @property
    def phi(self):
        """Capture threshold ``Phi = tau_max / (m z0 omega)`` [m/s] (paper Eq. 10, 13)."""
        return self._phi

    @property
    def sigma(self):
        """Maximum trunk angular acceleration ``sigma = tau_max / J`` [rad/s^2]."""
        return self._sigma


@dataclass(frozen=True)
class LipfmState:
    """
    LIPFM state.

    Parameters
    ----------
    x : float
        CoM horizontal position relative to the foot [m].
    x_dot : float
        CoM horizontal velocity [m/s].
    theta : float
        Trunk pitch [rad] (positive about +y, docs/conventions.md).
    theta_dot : float
        Trunk pitch rate [rad/s].

    Raises
    ------
    InvalidState
        If a value is not a finite real number.

    """

    x: float  # [m]
    x_dot: float  # [m/s]
    theta: float  # [rad]
    theta_dot: float  # [rad/s]

    def __post_init__(self):
        for name in ('x', 'x_dot', 'theta', 'theta_dot'):
            object.__setattr__(self, name, _checks.real(name, getattr(self, name), InvalidState))

    def as_array(self):
        """Return ``[x, x_dot, theta, theta_dot]`` as a float64 array of shape (4,)."""
        return np.array((self.x, self.x_dot, self.theta, self.theta_dot))

    def as_tuple(self):
        """Return ``(x, x_dot, theta, theta_dot)`` as plain floats."""
        return (self.x, self.x_dot, self.theta, self.theta_dot)

    @classmethod
    def from_sequence(cls, values):
        """Build a state from a length-4 sequence ``[x, x_dot, theta, theta_dot]``."""
        if isinstance(values, (str, bytes)):
            raise InvalidState(f'state must be a sequence of 4 numbers, got {values!r}')
        try:
            items = list(np.asarray(values, dtype=object).reshape(-1)) \
                if isinstance(values, np.ndarray) else list(values)
        except TypeError:
            raise InvalidState(
                f'state must be a LipfmState or a sequence of 4 numbers, got {values!r}') from None
        if len(items) != 4 or (isinstance(values, np.ndarray) and values.shape != (4,)):
            raise InvalidState(
                f'state must have 4 entries [x, x_dot, theta, theta_dot], got {values!r}')
        return cls(*items)


StateLike = Union[LipfmState, Sequence[float], np.ndarray]


def as_state(state):
    """
    Return ``state`` as a :class:`LipfmState` (accepts a 4-sequence or array).

    Raises
    ------
    InvalidState
        If it is not a state, a length-4 sequence, or holds non-finite values.

    """
    if isinstance(state, LipfmState):
        return state
    return LipfmState.from_sequence(state)


def _as_params(params):
    if not isinstance(params, LipfmParams):
        raise InvalidParameter(f'params must be a LipfmParams, got {params!r}')
    return params


def stable_offset(state, params):
    """
    Stable offset ``S = omega * x + x_dot`` [m/s] (paper Eq. 6, 8).

    Parameters
    ----------
    state : LipfmState or sequence of 4 floats
        ``[x, x_dot, theta, theta_dot]``.
    params : LipfmParams
        Model parameters.

    Returns
    -------
    float
        ``S`` [m/s].

    """
    state = as_state(state)
    return _as_params(params).omega * state.x + state.x_dot


def advance_constant_torque(state, params, tau, dt):
    """
    Exact LIPFM state after ``dt`` seconds of constant hip torque ``tau``.

    With ``x_eq = tau / (m g)`` (the equilibrium of ``x_ddot = omega^2 (x - x_eq)``)::

        S(dt) = omega x_eq + (S0 - omega x_eq) exp(omega dt)
        D(dt) = omega x_eq + (D0 - omega x_eq) exp(-omega dt)
        x = (S + D) / (2 omega),   x_dot = (S - D) / 2
        theta = theta0 + theta_dot0 dt + tau dt^2 / (2 J),   theta_dot = theta_dot0 + tau dt / J

    Parameters
    ----------
    state : LipfmState or sequence of 4 floats
        Initial state.
    params : LipfmParams
        Model parameters.
    tau : float
        Constant hip torque [N m] (any value; no saturation is applied).
    dt : float
        Duration [s], ``>= 0``.

    Returns
    -------
    LipfmState
        The state at ``dt``.

    """
    state = as_state(state)
    params = _as_params(params)
    tau = _checks.real('tau', tau, InvalidParameter)
    dt = _checks.real('dt', dt, InvalidParameter, nonnegative=True)
    return LipfmState(*_advance(state.as_tuple(), params, tau, dt))


def _advance(s, params, tau, dt):
    """Advance the tuple ``s`` by ``dt`` under constant ``tau`` (no validation)."""
    x, x_dot, theta, theta_dot = s
    if dt == 0.0:
        return s
    w = params.omega
    w_xeq = w * tau / (params.mass * params.gravity)
    s_rel = w * x + x_dot - w_xeq
    d_rel = w * x - x_dot - w_xeq
    if w * dt > _MAX_EXPONENT:
        if s_rel != 0.0:
            raise InvalidParameter(
                f'dt={dt!r} s is too long: the unstable mode grows beyond float range')
        growth, decay = 0.0, 0.0
    else:
        growth = math.exp(w * dt)
        decay = 1.0 / growth
    s_new = w_xeq + s_rel * growth
    d_new = w_xeq + d_rel * decay
    alpha = tau / params.inertia
    out = ((s_new + d_new) / (2.0 * w), 0.5 * (s_new - d_new),
           theta + dt * (theta_dot + 0.5 * alpha * dt), theta_dot + alpha * dt)
    if not all(map(math.isfinite, out)):
        raise InvalidParameter(f'dt={dt!r} s is too long: the state grows beyond float range')
    return out


def propagate(state, params, primitive, t):
    """
    Exact LIPFM state at time ``t`` under a primitive's torque.

    The torque is piecewise constant (``primitive.segments()``), and zero after
    ``primitive.T``; each piece is integrated in closed form
    (:func:`advance_constant_torque`), so no numerical ODE is involved.

    Parameters
    ----------
    state : LipfmState or sequence of 4 floats
        State at ``t = 0`` (the start of the primitive).
    params : LipfmParams
        Model parameters.
    primitive : Primitive
        Anything with a ``segments()`` method returning ``(duration, tau)``
        pairs, e.g. :class:`hip_reflex.planning.primitives.Primitive`.
    t : float or array_like of float
        Time(s) since the start [s], ``>= 0``; ``t > T`` is allowed.

    Returns
    -------
    LipfmState or numpy.ndarray
        A :class:`LipfmState` for scalar ``t``; an array of shape ``(n, 4)``
        (rows ``[x, x_dot, theta, theta_dot]``) for a 1-D ``t``.

    Raises
    ------
    InvalidParameter
        For negative, non-finite or malformed ``t``, or if the unstable mode
        would overflow a float.

    """
    state = as_state(state)
    params = _as_params(params)
    try:
        segments = list(primitive.segments())
    except AttributeError:
        raise InvalidParameter(
            f'primitive must provide segments(), got {primitive!r}') from None
    segments.append((math.inf, 0.0))
    if np.ndim(t) == 0 and not isinstance(t, np.ndarray):
        t = _checks.real('t', t, InvalidParameter, nonnegative=True)
        s = state.as_tuple()
        start = 0.0
        for duration, tau in segments:
            end = start + duration
            if t <= end:
                return LipfmState(*_advance(s, params, tau, t - start))
            s = _advance(s, params, tau, duration)
            start = end
    times = _checks.finite_array('t', t, InvalidParameter)
    if times.ndim != 1:
        raise InvalidParameter(f't must be a scalar or 1-D array, got shape {times.shape}')
    if (times < 0.0).any():
        raise InvalidParameter(f't must be >= 0, got {times[times < 0.0][0]!r}')
    return _propagate_array(state, params, segments, times)


def _propagate_array(state, params, segments, times):
    """Vectorised :func:`propagate` for a 1-D array of times."""
    starts, boundary_states, torques = [], [], []
    s, start = state.as_tuple(), 0.0
    for duration, tau in segments:
        starts.append(start)
        boundary_states.append(s)
        torques.append(tau)
        if math.isinf(duration):
            break
        s = _advance(s, params, tau, duration)
        start += duration
    starts = np.asarray(starts)
    idx = np.searchsorted(starts, times, side='right') - 1
    idx = np.clip(idx, 0, len(starts) - 1)
    # A zero-length segment shares its start with the next one; searchsorted
    # with side='right' already picks the last of equal starts.
    base = np.asarray(boundary_states)[idx]
    tau = np.asarray(torques)[idx]
    dt = times - starts[idx]
    w = params.omega
    w_xeq = w * tau / (params.mass * params.gravity)
    s_rel = w * base[:, 0] + base[:, 1] - w_xeq
    d_rel = w * base[:, 0] - base[:, 1] - w_xeq
    if (w * dt > _MAX_EXPONENT).any() and (s_rel[w * dt > _MAX_EXPONENT] != 0.0).any():
        raise InvalidParameter('t is too long: the unstable mode grows beyond float range')
    with np.errstate(over='ignore'):
        growth = np.exp(np.minimum(w * dt, _MAX_EXPONENT))
    s_new = w_xeq + np.where(s_rel == 0.0, 0.0, s_rel * growth)
    d_new = w_xeq + d_rel / growth
    alpha = tau / params.inertia
    out = np.empty((times.size, 4))
    out[:, 0] = (s_new + d_new) / (2.0 * w)
    out[:, 1] = 0.5 * (s_new - d_new)
    out[:, 2] = base[:, 2] + dt * (base[:, 3] + 0.5 * alpha * dt)
    out[:, 3] = base[:, 3] + alpha * dt
    if not np.isfinite(out).all():
        raise InvalidParameter('t is too long: the state grows beyond float range')
    return out


def lipfm_matrices(params):
    """
    Return ``(A, B)`` of Eq. (39): shapes (4, 4) and (4, 1).

    Parameters
    ----------
    params : LipfmParams
        Model parameters.

    Returns
    -------
    tuple of numpy.ndarray
        ``A`` and ``B``.

    """
    if not isinstance(params, LipfmParams):
        raise InvalidParameter(f'params must be a LipfmParams, got {params!r}')
    a_mat = np.zeros((4, 4))
    a_mat[0, 1] = 1.0
    a_mat[1, 0] = params.gravity / params.com_height  # omega^2
    a_mat[2, 3] = 1.0
    b_mat = np.array([[0.0], [-1.0 / (params.mass * params.com_height)], [0.0],
                      [1.0 / params.inertia]])
    return a_mat, b_mat


def discretise(a_mat, b_mat, dt):
    """
    Return the zero-order hold ``(Ad, Bd)`` of ``s_dot = A s + B tau`` over ``dt`` [s].

    ``Ad = e^{A dt}``, ``Bd = int_0^dt e^{A t} dt B`` (``scipy.signal.cont2discrete``):
    the torque held constant over each ``dt``, as a controller holds its command.
    """
    ad, bd, _, _, _ = cont2discrete((a_mat, b_mat, np.eye(4), np.zeros((4, 1))), dt,
                                    method='zoh')
    return ad, bd
