"""
The LQR's predicted settling time on the LIPFM: how long the LQR alone would need for a push.

:func:`lqr_settling_time` runs the saturated LQR law
(:func:`hip_reflex.control.lqr.saturated_law`) on the exact LIPFM, the torque
held over each ``step`` (exact under constant torque,
:func:`hip_reflex.model.lipfm.advance_constant_torque`), and returns the first
time from which the state stays inside a box (the followers' hand-over box).
The closed-loop followers compare it with the primitive's duration ``T`` in
the same model: the hand-over rule of docs/control.md.
"""

import math

from hip_reflex import _checks
from hip_reflex.control.lqr import saturated_law
from hip_reflex.errors import InvalidParameter
from hip_reflex.model.lipfm import _advance, LipfmParams

__all__ = ['lqr_settling_time']


def lqr_settling_time(state, params: LipfmParams, gain, box, *, step: float = 0.005,
                      horizon: float = 4.0, deadline: float = math.inf) -> float:
    """
    Return the time [s] the saturated LQR needs to bring ``state`` into ``box`` for good.

    Parameters
    ----------
    state : sequence of 4 float
        ``(x, x_dot, theta, theta_dot)`` at the push.
    params : LipfmParams
        The model (its ``tau_max`` is the saturation).
    gain : sequence of 4 float
        The LQR gain ``K``.
    box : tuple of 3 float
        ``|S|`` [m/s], ``|theta|`` [rad], ``|theta_dot|`` [rad/s] bounds, each > 0.
    step : float
        The torque is held this long [s] (the prediction's resolution), > 0.
    horizon : float
        Longest prediction [s], >= ``step``.
    deadline : float
        Stop early, with ``math.inf``, if the state is outside the box at this
        time [s] (the caller only asks whether the LQR settles before it).

    Returns
    -------
    float
        The first time after which the state stays in the box until ``horizon``;
        ``math.inf`` if it is not in the box at ``horizon`` or at ``deadline``
        (or the model state grows beyond float range).

    Raises
    ------
    InvalidParameter
        If ``box``, ``step`` or ``horizon`` is not as described (the message names it).

    """
    if not isinstance(params, LipfmParams):
        raise InvalidParameter(f'params must be a LipfmParams, got {params!r}')
    step = _checks.real('step', step, InvalidParameter, positive=True)
    horizon = _checks.real('horizon', horizon, InvalidParameter, positive=True)
    if horizon < step:
        raise InvalidParameter(f'horizon ({horizon!r} s) must be >= step ({step!r} s)')
    if not (isinstance(deadline, (int, float)) and deadline >= 0.0):
        raise InvalidParameter(f'deadline must be a time >= 0 [s], got {deadline!r}')
    box = tuple(box)
    if len(box) != 3 or not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0
                                for v in box):
        raise InvalidParameter(f'box must be 3 finite bounds > 0, got {box!r}')
    s = tuple(float(v) for v in state)
    omega, tau_max = params.omega, params.tau_max
    inside_since = None
    for k in range(int(math.floor(horizon / step + 1e-9)) + 1):
        inside = (abs(omega * s[0] + s[1]) < box[0] and abs(s[2]) < box[1]
                  and abs(s[3]) < box[2])
        if not inside:
            inside_since = None
            if k * step >= deadline:
                return math.inf
        elif inside_since is None:
            inside_since = k * step
        tau = saturated_law(gain, s[0], s[1], s[2], s[3], tau_max)
        try:
            s = _advance(s, params, tau, step)
        except InvalidParameter:  # the unstable mode ran away: never settles
            return math.inf
    return math.inf if inside_since is None else inside_since
