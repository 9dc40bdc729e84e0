"""
LQR for the linearised standing biped (paper Eq. 39) and its saturated law.

State ``s = [x, x_dot, theta, theta_dot]``, input the hip torque ``tau``::

    s_dot = A s + B tau,
    A = [[0, 1, 0, 0], [omega^2, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]],
    B = [0, -1/(m z0), 0, 1/J]^T.

:func:`design_lqr` minimises ``int (s^T Q s + r tau^2) dt`` (continuous
algebraic Riccati equation) or, with ``dt``, the sum over ticks of the
zero-order-hold discretisation (discrete Riccati equation), both via scipy.
The law is ``tau = clip(-K s, -tau_max, tau_max)`` (:func:`lqr_torque`).

"""

import math

from hip_reflex import _checks
from hip_reflex.errors import InvalidParameter
from hip_reflex.model.lipfm import as_state, discretise, lipfm_matrices
import numpy as np
from scipy.linalg import solve_continuous_are, solve_discrete_are

__all__ = ['closed_loop_eigenvalues', 'design_lqr', 'integral_eigenvalues', 'lipfm_matrices',
           'lqr_torque']


def _weights(q, r):
    q_arr = _checks.finite_array('q', q, InvalidParameter)
    if q_arr.shape == (4,):
        q_mat = np.diag(q_arr)
    elif q_arr.shape == (4, 4):
        q_mat = q_arr
    else:
        raise InvalidParameter(f'q must be 4 diagonal weights or a 4x4 matrix, got shape '
                               f'{q_arr.shape}')
    if not np.allclose(q_mat, q_mat.T, rtol=1e-12, atol=1e-12 * (1 + np.abs(q_mat).max())):
        raise InvalidParameter(f'Q must be symmetric, got {q_mat.tolist()}')
    q_mat = 0.5 * (q_mat + q_mat.T)
    eig = np.linalg.eigvalsh(q_mat)
    if eig.min() < -1e-12 * max(1.0, np.abs(eig).max()):
        raise InvalidParameter(f'Q must be positive semidefinite, its smallest eigenvalue is '
                               f'{eig.min():.6g} (Q = {q_mat.tolist()})')
    r_arr = _checks.finite_array('r', r, InvalidParameter)
    if r_arr.size != 1 or r_arr.ndim > 2:
        raise InvalidParameter(f'r must be a scalar (one input), got shape {r_arr.shape}')
    r_val = float(r_arr.reshape(-1)[0])
    if not r_val > 0.0:
        raise InvalidParameter(f'R must be positive definite (r > 0), got r={r_val!r}')
    return q_mat, np.array([[r_val]])


def design_lqr(params, q, r, dt=None):
    """
    Design the LQR gain ``K`` for the state ``[x, x_dot, theta, theta_dot]`` of Eq. (39).

    Parameters
    ----------
    params : LipfmParams
        Model parameters.
    q : array_like
        State weight: 4 diagonal entries or a symmetric positive semidefinite
        4x4 matrix (units: 1/m^2, s^2/m^2, 1/rad^2, s^2/rad^2, times the
        cost's unit).
    r : float
        Torque weight ``> 0`` [1/(N m)^2 in the cost's unit].
    dt : float, optional
        Control period [s].  ``None``: continuous-time design
        (``scipy.linalg.solve_continuous_are``, ``K = R^-1 B^T P``).  Else the
        zero-order-hold discretisation (``scipy.signal.cont2discrete``) and
        ``scipy.linalg.solve_discrete_are``, ``K = (R + B^T P B)^-1 B^T P A``;
        it tends to the continuous gain as ``dt -> 0`` (the discrete cost is
        the continuous one divided by ``dt``, which leaves ``K`` unchanged).

    Returns
    -------
    numpy.ndarray
        ``K`` of shape (4,): ``tau = -K @ s``.

    Raises
    ------
    InvalidParameter
        If Q is not symmetric positive semidefinite, R not positive, ``dt``
        not a positive finite number, ``(A, B)`` not controllable, or no
        stabilising solution exists (e.g. Q does not weight the pitch).

    """
    a_mat, b_mat = lipfm_matrices(params)
    q_mat, r_mat = _weights(q, r)
    ctrb = np.hstack([np.linalg.matrix_power(a_mat, k) @ b_mat for k in range(4)])
    rank = np.linalg.matrix_rank(ctrb)
    if rank < 4:
        raise InvalidParameter(f'(A, B) is not controllable (rank {rank} < 4)')
    try:
        if dt is None:
            p_mat = solve_continuous_are(a_mat, b_mat, q_mat, r_mat)
            gain = np.linalg.solve(r_mat, b_mat.T @ p_mat)
        else:
            dt = _checks.real('dt', dt, InvalidParameter, positive=True)
            ad, bd = discretise(a_mat, b_mat, dt)
            p_mat = solve_discrete_are(ad, bd, q_mat, r_mat)
            gain = np.linalg.solve(r_mat + bd.T @ p_mat @ bd, bd.T @ p_mat @ ad)
    except (np.linalg.LinAlgError, ValueError) as err:
        raise InvalidParameter(f'no stabilising LQR solution for Q={q_mat.tolist()}, '
                               f'r={float(r_mat[0, 0])!r}: {err}') from None
    gain = gain.reshape(4)
    eig = closed_loop_eigenvalues(params, gain, dt)
    stable = (np.abs(eig) < 1.0 - 1e-12).all() if dt is not None else (eig.real < 0.0).all()
    if not np.isfinite(gain).all() or not stable:
        raise InvalidParameter(
            f'the LQR with Q={q_mat.tolist()} is not stabilising (closed-loop eigenvalues '
            f'{np.round(eig, 6).tolist()}): Q must weight the pitch and the CoM (detectability)')
    return gain


def _gain_row(gain) -> np.ndarray:
    """Return ``K`` as a 1 x 4 row; raise InvalidParameter unless it is 4 finite numbers."""
    k = _checks.finite_array('gain', gain, InvalidParameter).reshape(1, -1)
    if k.shape != (1, 4):
        raise InvalidParameter(f'gain must have 4 entries, got shape {k.shape}')
    return k


def closed_loop_eigenvalues(params, gain, dt=None):
    """
    Return the eigenvalues of ``A - B K`` (continuous) or ``Ad - Bd K`` (ZOH at ``dt``).

    Parameters
    ----------
    params : LipfmParams
        Model parameters.
    gain : array_like
        ``K``, 4 entries.
    dt : float, optional
        Control period [s] for the discrete closed loop.

    Returns
    -------
    numpy.ndarray
        Four complex eigenvalues.

    """
    a_mat, b_mat = lipfm_matrices(params)
    k = _gain_row(gain)
    if dt is not None:
        dt = _checks.real('dt', dt, InvalidParameter, positive=True)
        a_mat, b_mat = discretise(a_mat, b_mat, dt)
    return np.linalg.eigvals(a_mat - b_mat @ k)


def integral_eigenvalues(params, gain, integral_gain):
    """
    Return the eigenvalues of the LQR augmented with the pitch integral (continuous).

    The state ``(x, x_dot, theta, theta_dot, z)`` with ``z_dot = theta`` and
    ``tau = -K s - k_i z`` (the trim of :mod:`hip_reflex.control.payload`).

    Parameters
    ----------
    params : LipfmParams
        Model parameters.
    gain : array_like
        ``K``, 4 entries.
    integral_gain : float
        ``k_i`` [N m / (rad s)].

    Returns
    -------
    numpy.ndarray
        Five complex eigenvalues.

    """
    a_mat, b_mat = lipfm_matrices(params)
    k = _gain_row(gain).reshape(-1)
    k_i = _checks.real('integral_gain', integral_gain, InvalidParameter)
    a_aug = np.zeros((5, 5))
    a_aug[:4, :4] = a_mat
    a_aug[4, 2] = 1.0
    b_aug = np.vstack([b_mat, [[0.0]]])
    return np.linalg.eigvals(a_aug - b_aug @ np.append(k, k_i).reshape(1, 5))


def saturated_law(gain, x, x_dot, theta, theta_dot, tau_max, bias=0.0):
    """
    Saturated LQR law ``tau = bias + clip(-K s, +-(tau_max - |bias|))`` [N m] on plain floats.

    The kernel of :func:`lqr_torque` without its input validation (numpy, tens
    of microseconds), for control paths where ``K`` was validated once when it
    was designed: the commander, the LQR node, the orbit tail (pass the state
    minus its reference).  A non-finite result gives 0 N m.

    Parameters
    ----------
    gain : sequence of 4 float
        ``K`` for ``[x, x_dot, theta, theta_dot]``.
    x, x_dot, theta, theta_dot : float
        The state (or its deviation from a reference).
    tau_max : float
        Torque limit [N m], ``> 0``.
    bias : float
        A torque held under the feedback [N m], ``|bias| <= tau_max`` (the
        payload's hold, :mod:`hip_reflex.control.payload`).  The feedback gets
        the same limit both ways, what the bias leaves: a robot whose hold
        spends 6 of 20 N m brakes with 14 N m, so it may not push with 26.

    Returns
    -------
    float
        The hip torque, ``|tau| <= tau_max``.

    """
    tau = -(gain[0] * x + gain[1] * x_dot + gain[2] * theta + gain[3] * theta_dot)
    if not math.isfinite(tau) or not math.isfinite(bias):
        return 0.0
    limit = tau_max - abs(bias)
    return bias + (limit if tau > limit else (-limit if tau < -limit else tau))


def lqr_torque(gain, state, tau_max):
    """
    Saturated LQR law ``tau = clip(-K s, -tau_max, tau_max)`` [N m].

    Parameters
    ----------
    gain : array_like
        ``K`` (4 entries), e.g. from :func:`design_lqr`.
    state : LipfmState or sequence of 4 floats
        ``[x, x_dot, theta, theta_dot]``.
    tau_max : float
        Torque limit [N m], ``> 0``.

    Returns
    -------
    float
        The hip torque.

    """
    k = _checks.finite_array('gain', gain, InvalidParameter).reshape(-1)
    if k.shape != (4,):
        raise InvalidParameter(f'gain must have 4 entries, got shape {k.shape}')
    tau_max = _checks.real('tau_max', tau_max, InvalidParameter, positive=True)
    s = as_state(state)
    return float(saturated_law(k, s.x, s.x_dot, s.theta, s.theta_dot, tau_max))
