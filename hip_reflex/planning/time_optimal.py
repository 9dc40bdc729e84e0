"""
The least recovery time on the LIPFM: no bounded hip torque recovers a push sooner.

A reference for the reflex's speed (docs/control.md).  The primitive of
paper section 4 brings the state exactly to rest at its ``T`` with the
budget ``kappa tau_max``; the recovery test (:mod:`hip_reflex.eval.recovery`)
asks less, a box about rest held for good, and any torque up to ``tau_max``
may be used.  The least time into that box is a linear programme.

With the torque held over each ``step`` (zero-order hold), the LIPFM (paper
Eqs. 3-4) is the linear recursion ``s[k+1] = A s[k] + B tau[k]``
(:func:`hip_reflex.model.lipfm.discretise`, as the discrete LQR's).  ``N`` steps are
enough when torques ``|tau[k]| <= tau_max`` exist with

* ``|theta[k]| <= theta_max`` at every step (the pitch limit),
* ``s[k]`` inside the box, ``|S| = |omega x + x_dot|``, ``|theta|``,
  ``|theta_dot|`` below its bounds, for ``N <= k <= N + H``, and
* ``S = theta = theta_dot = 0`` at ``N + H`` (``H = hold / step``): the rest
  of the stable orbit, where zero torque keeps the state in the box for good.

Inside the box is not yet recovered: removing an offset ``S`` turns the
trunk (the torque that moves the CoM spins it), so from ``S = 8 mm/s`` at
rest the box is left for 0.1 s whatever the torque (``step`` 0.01 s, ``hold``
1.5 s; 0.11 s with the default 1 s).

This is a feasibility linear programme in the ``tau[k]``
(:func:`scipy.optimize.linprog`, HiGHS).  Feasibility is monotone in ``N``
(a feasible sequence stays feasible when zero torque is appended at the
rest), so the least ``N`` is found by bisection.  The grid restricts the
torque to ``step``-long pieces and checks the box at the grid points only:
the time is accurate to about one ``step``.  The actuator's delay and the
sensors are left out: no controller of this model is faster.
"""

import math

from hip_reflex import _checks
from hip_reflex.errors import InvalidParameter
from hip_reflex.model.lipfm import as_state, discretise, lipfm_matrices, LipfmParams
import numpy as np
from scipy.optimize import linprog

__all__ = ['least_recovery_time']


def _responses(a, b, s0, steps):
    """
    Return ``free`` (steps + 1, 4) and ``gain`` (steps + 1, 4, steps).

    ``s[k] = free[k] + gain[k] @ tau``: the state after ``k`` steps from
    ``s0`` under the torques ``tau[0 .. steps - 1]``.
    """
    free = np.empty((steps + 1, 4))
    gain = np.zeros((steps + 1, 4, steps))
    free[0] = s0
    for k in range(1, steps + 1):
        free[k] = a @ free[k - 1]
        gain[k] = a @ gain[k - 1]
        gain[k, :, k - 1] = b
    return free, gain


def _feasible(free, gain, n, hold_steps, omega, box, theta_max, tau_max):
    """Return whether the state can be in ``box`` from step ``n`` on (the linear programme)."""
    m = n + hold_steps
    if m == 0:
        return False
    g = gain[1:m + 1, :, :m]  # (m, 4, m)
    f = free[1:m + 1]
    rows, bounds = [], []

    def bounded(coefficients, limit, first, last=m):
        """Rows ``-limit <= coefficients . s[k] <= limit`` for steps ``first .. last``."""
        c = np.asarray(coefficients)
        forced = np.einsum('j,kjt->kt', c, g[first - 1:last])
        unforced = f[first - 1:last] @ c
        rows.extend((forced, -forced))
        bounds.extend((limit - unforced, limit + unforced))

    s_row = (omega, 1.0, 0.0, 0.0)
    theta_row = (0.0, 0.0, 1.0, 0.0)
    rate_row = (0.0, 0.0, 0.0, 1.0)
    first = max(n, 1)
    pitch = box[1] if theta_max is None else min(box[1], theta_max)
    if theta_max is not None and first > 1:  # before the box: the pitch limit alone
        bounded(theta_row, theta_max, 1, first - 1)
    bounded(s_row, box[0], first)
    bounded(theta_row, pitch, first)
    bounded(rate_row, box[2], first)
    rest = np.array([s_row, theta_row, rate_row])
    result = linprog(np.zeros(m), A_ub=np.vstack(rows), b_ub=np.concatenate(bounds),
                     A_eq=rest @ g[-1], b_eq=-(rest @ f[-1]),
                     bounds=[(-tau_max, tau_max)] * m, method='highs')
    if result.status not in (0, 2):  # 0: solved (feasible), 2: infeasible
        raise RuntimeError(f'least_recovery_time: linprog failed at {n} steps: '
                           f'{result.message}')
    return result.status == 0


def least_recovery_time(state, params: LipfmParams, box, *, theta_max=None, step=0.01,
                        hold=1.0, horizon=3.0) -> float:
    """
    Return the least time [s] after which bounded hip torque keeps ``state`` in ``box``.

    Parameters
    ----------
    state : LipfmState or sequence of 4 float
        ``(x, x_dot, theta, theta_dot)`` at the push [m, m/s, rad, rad/s].
    params : LipfmParams
        The model; ``|tau| <= params.tau_max``.
    box : tuple of 3 float
        ``|S|`` [m/s], ``|theta|`` [rad], ``|theta_dot|`` [rad/s] bounds, each
        finite and > 0 (the recovery test's,
        :data:`hip_reflex.eval.recovery.RECOVERY`).
    theta_max : float, optional
        Pitch limit [rad] at every step, > 0; None: none.
    step : float
        Torque hold and time resolution [s], > 0.
    hold : float
        The state must reach the rest of the stable orbit within this long
        after entering the box [s], >= ``step``: the certificate that it stays.
        A longer one can only lower the time; for pushes of 0.4-0.8 of the
        capture limit 0.5, 1 and 2 s give the same, while a small offset
        at the box's edge needs a long one (``S = 5 mm/s`` at rest: 0.03 s
        with 0.5 s, 0 with 1.5 s).
    horizon : float
        Longest time searched [s], >= ``step``.

    Returns
    -------
    float
        A multiple of ``step``; 0 if ``state`` is inside the box already and
        can be kept there; ``math.inf`` if the box cannot be reached within
        ``horizon`` (beyond the capture region ``|S0| < Phi``, or the pitch
        limit).

    Raises
    ------
    InvalidParameter
        If an argument is not as described (the message names it).
    RuntimeError
        If the linear-programme solver fails (neither solved nor infeasible).

    """
    if not isinstance(params, LipfmParams):
        raise InvalidParameter(f'params must be a LipfmParams, got {params!r}')
    s0 = np.asarray(as_state(state).as_tuple())
    box = tuple(box) if isinstance(box, (tuple, list)) else box
    if not (isinstance(box, tuple) and len(box) == 3):
        raise InvalidParameter(f'box must be 3 bounds (S, theta, theta_dot), got {box!r}')
    box = tuple(_checks.real(f'box[{i}]', v, InvalidParameter, positive=True)
                for i, v in enumerate(box))
    theta_max = _checks.optional_positive('theta_max', theta_max, InvalidParameter)
    step = _checks.real('step', step, InvalidParameter, positive=True)
    hold = _checks.real('hold', hold, InvalidParameter, positive=True)
    horizon = _checks.real('horizon', horizon, InvalidParameter, positive=True)
    for name, value in (('hold', hold), ('horizon', horizon)):
        if value < step:
            raise InvalidParameter(f'{name} ({value!r} s) must be >= step ({step!r} s)')
    if theta_max is not None and abs(s0[2]) > theta_max:
        return math.inf
    hold_steps = int(math.ceil(hold / step - 1e-9))
    most = int(math.floor(horizon / step + 1e-9))
    a, b = discretise(*lipfm_matrices(params), step)
    b = b.ravel()
    free, gain = _responses(a, b, s0, most + hold_steps)
    omega = params.omega

    def feasible(n):
        return _feasible(free, gain, n, hold_steps, omega, box, theta_max, params.tau_max)

    inside = (abs(omega * s0[0] + s0[1]) <= box[0] and abs(s0[2]) <= box[1]
              and abs(s0[3]) <= box[2])
    if inside and feasible(0):
        return 0.0
    if not feasible(most):
        return math.inf
    lo, hi = 0, most  # infeasible at lo, feasible at hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return hi * step
