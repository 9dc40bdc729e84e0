"""
Least-squares identification of the effective LIPFM, ROS-free.

From logged arrays ``t, x, x_dot, theta, theta_dot`` (the estimator's output)
and the hip torque ``tau`` on the trunk (commanded or measured), fit the model
of paper Eqs. 3-4 with a CoM offset and a torque delay::

    x_ddot(t)     = omega^2 (x(t) - x_off) - g_tau tau(t - delay)
    theta_ddot(t) = tau(t - delay) / J + theta_bias

Accelerations come from the logged velocities by a Savitzky-Golay derivative
(:func:`scipy.signal.savgol_filter`); each equation is linear in its unknowns
(``omega^2, g_tau, omega^2 x_off`` and ``1/J, theta_bias``) and solved by
:func:`numpy.linalg.lstsq`; the delay is the grid value with the smallest
total normalised residual (the SEA lag).  The result maps onto
:class:`hip_reflex.model.lipfm.LipfmParams` by ``z0 = g / omega^2`` and
``m = 1 / (g_tau z0)``.

"""

from dataclasses import dataclass
import math

from hip_reflex.errors import InvalidInput
from hip_reflex.model.lipfm import LipfmParams
import numpy as np

__all__ = ['IdentificationError', 'IdentifiedModel', 'identify_lipfm']


class IdentificationError(InvalidInput):
    """The logged data cannot identify the model (too short, not excited, malformed)."""


@dataclass(frozen=True)
class IdentifiedModel:
    """
    Identified effective LIPFM.

    Attributes
    ----------
    omega : float
        ``sqrt(g / z0)`` [1/s].
    torque_gain : float
        ``1 / (m z0)`` [1/(kg m)].
    inertia : float
        Trunk pitch inertia ``J`` [kg m^2].
    com_height : float
        ``z0 = g / omega^2`` [m].
    mass : float
        ``1 / (torque_gain z0)`` [kg] (effective).
    com_offset : float
        ``x_off`` [m]: where the unforced CoM balances, relative to the foot centre.
    theta_bias : float
        Constant pitch acceleration not explained by ``tau`` [rad/s^2].
    delay : float
        Torque delay [s], a whole number of samples; it includes half a sample
        of the zero-order hold (the central-difference acceleration at sample
        ``k`` averages the steps before and after it).
    residual_x, residual_theta : float
        RMS residual of the two fits [m/s^2], [rad/s^2].
    relative_residual_x, relative_residual_theta : float
        Residual RMS over the RMS of the fitted acceleration [-].
    samples : int
        Samples used.

    """

    omega: float
    torque_gain: float
    inertia: float
    com_height: float
    mass: float
    com_offset: float
    theta_bias: float
    delay: float
    residual_x: float
    residual_theta: float
    relative_residual_x: float
    relative_residual_theta: float
    samples: int

    def lipfm_params(self, tau_max, gravity=9.81):
        """Return :class:`LipfmParams` with these effective values and ``tau_max`` [N m]."""
        return LipfmParams(mass=self.mass, com_height=self.com_height, inertia=self.inertia,
                           tau_max=tau_max, gravity=gravity)


def _array(name, value, n=None):
    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise IdentificationError(f'{name} must be numeric, got {value!r}') from None
    if n is not None and arr.size != n:
        raise IdentificationError(f'{name} has {arr.size} samples, expected {n}')
    if not np.all(np.isfinite(arr)):
        raise IdentificationError(f'{name} holds non-finite values')
    return arr


def identify_lipfm(t, x, x_dot, theta, theta_dot, tau, *, gravity=9.81,
                   delays=np.arange(0.0, 0.0205, 0.001), window=0.025, trim=0.05):
    """
    Fit the effective LIPFM to logged data by least squares.

    Parameters
    ----------
    t : array (n,)
        Uniformly sampled times [s], increasing.
    x, x_dot, theta, theta_dot : array (n,)
        Estimated state (CoM relative to the foot [m], [m/s]; pitch [rad], [rad/s]).
    tau : array (n,)
        Hip torque on the trunk [N m] (commanded: the delay absorbs the actuator lag).
    gravity : float
        ``g`` [m/s^2] for ``z0 = g / omega^2``.
    delays : array
        Candidate torque delays [s], >= 0.
    window : float
        Savitzky-Golay window [s] for the accelerations.
    trim : float
        Time cut from both ends [s] (filter edges, delay shift).

    Returns
    -------
    IdentifiedModel

    Raises
    ------
    IdentificationError
        If the arrays are malformed, not uniformly sampled, too short, or the
        torque does not excite the model (a singular fit).

    """
    from scipy.signal import savgol_filter
    t = _array('t', t)
    n = t.size
    if n < 200:
        raise IdentificationError(f'need at least 200 samples, got {n}')
    x, x_dot, theta, theta_dot, tau = (_array(name, v, n) for name, v in (
        ('x', x), ('x_dot', x_dot), ('theta', theta), ('theta_dot', theta_dot), ('tau', tau)))
    dt = np.diff(t)
    step = float(np.median(dt))
    if step <= 0.0 or np.max(np.abs(dt - step)) > 1e-6 + 1e-3 * step:
        raise IdentificationError(
            f'samples must be uniform and increasing (median step {step!r} s)')
    delays = _array('delays', delays)
    if delays.size == 0 or np.any(delays < 0.0):
        raise IdentificationError(
            f'delays must be a non-empty array of values >= 0, got {delays!r}')
    win = max(5, int(round(window / step)) | 1)
    x_ddot = savgol_filter(x_dot, win, 3, deriv=1, delta=step)
    theta_ddot = savgol_filter(theta_dot, win, 3, deriv=1, delta=step)
    x_s = savgol_filter(x, win, 3)
    edge = int(round(max(trim, delays.max() + window) / step))
    if n - 2 * edge < 100:
        raise IdentificationError(f'too short after trimming {edge} samples per end: {n} samples')
    sl = slice(edge, n - edge)
    best = None
    for delay in delays:
        shift = int(round(delay / step))
        tau_d = np.roll(tau, shift)[sl]
        a_x = np.column_stack((x_s[sl], -tau_d, -np.ones_like(tau_d)))
        a_t = np.column_stack((tau_d, np.ones_like(tau_d)))
        if np.linalg.matrix_rank(a_x) < 3 or np.linalg.matrix_rank(a_t) < 2:
            raise IdentificationError('the torque does not excite the model (singular fit)')
        cx, *_ = np.linalg.lstsq(a_x, x_ddot[sl], rcond=None)
        ct, *_ = np.linalg.lstsq(a_t, theta_ddot[sl], rcond=None)
        rx = x_ddot[sl] - a_x @ cx
        rt = theta_ddot[sl] - a_t @ ct
        rel_x = float(np.sqrt(np.mean(rx ** 2)) / max(np.sqrt(np.mean((a_x @ cx) ** 2)), 1e-300))
        rel_t = float(np.sqrt(np.mean(rt ** 2)) / max(np.sqrt(np.mean((a_t @ ct) ** 2)), 1e-300))
        score = rel_x + rel_t
        if best is None or score < best[0]:
            best = (score, delay, cx, ct, rx, rt, rel_x, rel_t)
    _, delay, cx, ct, rx, rt, rel_x, rel_t = best
    w2, gain, c_off = (float(v) for v in cx)
    inv_j, bias = (float(v) for v in ct)
    if w2 <= 0.0 or gain <= 0.0 or inv_j <= 0.0:
        raise IdentificationError(f'non-physical fit: omega^2 = {w2:.4g}, torque gain = '
                                  f'{gain:.4g}, 1/J = {inv_j:.4g}')
    z0 = gravity / w2
    return IdentifiedModel(
        omega=math.sqrt(w2), torque_gain=gain, inertia=1.0 / inv_j, com_height=z0,
        mass=1.0 / (gain * z0), com_offset=c_off / w2, theta_bias=bias, delay=float(delay),
        residual_x=float(np.sqrt(np.mean(rx ** 2))),
        residual_theta=float(np.sqrt(np.mean(rt ** 2))),
        relative_residual_x=rel_x, relative_residual_theta=rel_t, samples=int(sl.stop - sl.start))
