"""
Planar kinematics of the simulated biped (docs/conventions.md).

Generalised coordinates ``q = (x_t, z_t, theta, q_hip_l, q_knee_l, q_hip_r,
q_knee_r)``: trunk frame (= hip axis) position in world x-z [m], trunk pitch
[rad], joint angles [rad]. The trunk CoM is ``(trunk_com_offset_x,
trunk_com_offset_z)`` in the trunk frame, ``R_y(theta)`` of it in the world:
``(cx cos theta + cz sin theta, -cx sin theta + cz cos theta)``. A link of
length ``l`` at absolute angle ``phi`` (from world -z, about +y) spans
``(-l sin phi, -l cos phi)``, with ``phi_thigh = theta + q_hip`` and
``phi_shank = theta + q_hip + q_knee``.

Used to set up consistent initial states (reset, impulses); the ground truth of
the plant comes from PyBullet's link states, not from here.
"""

import numpy as np
from scipy.optimize import fsolve

from sim_bridge.config import SimConfig
from sim_bridge.errors import InvalidSimInput

N_Q = 7
LEGS = ((3, 4), (5, 6))  # indices of (hip, knee) of the left and right leg in q


class KinematicsError(InvalidSimInput):
    """No posture satisfies the requested CoM / foot / pitch constraints."""


def _seg(phi: float, length: float) -> np.ndarray:
    return np.array([-length * np.sin(phi), -length * np.cos(phi)])


def _dseg(phi: float, length: float) -> np.ndarray:
    return np.array([-length * np.cos(phi), length * np.sin(phi)])


def leg_points(cfg: SimConfig, q: np.ndarray, leg: int) -> dict:
    """World (x, z) of hip, thigh CoM, knee, shank CoM and foot centre of one leg."""
    hip = np.array([q[0], q[1]])
    ih, ik = LEGS[leg]
    phi1 = q[2] + q[ih]
    phi2 = phi1 + q[ik]
    knee = hip + _seg(phi1, cfg.thigh_length)
    return {
        'hip': hip,
        'thigh_com': hip + _seg(phi1, cfg.thigh_com_fraction * cfg.thigh_length),
        'knee': knee,
        'shank_com': knee + _seg(phi2, cfg.shank_com_fraction * cfg.shank_length),
        'foot': knee + _seg(phi2, cfg.shank_length),
    }


def _point_jacobian(cfg: SimConfig, q: np.ndarray, leg: int,
                    thigh_len: float, shank_len: float) -> np.ndarray:
    """Jacobian (2, 7) of hip + seg(phi1, thigh_len) + seg(phi2, shank_len)."""
    ih, ik = LEGS[leg]
    phi1 = q[2] + q[ih]
    phi2 = phi1 + q[ik]
    d1 = _dseg(phi1, thigh_len)
    d2 = _dseg(phi2, shank_len)
    jac = np.zeros((2, N_Q))
    jac[0, 0] = 1.0
    jac[1, 1] = 1.0
    jac[:, 2] = d1 + d2
    jac[:, ih] = d1 + d2
    jac[:, ik] = d2
    return jac


def foot_jacobian(cfg: SimConfig, q: np.ndarray, leg: int) -> np.ndarray:
    """d(foot centre)/dq, shape (2, 7)."""
    return _point_jacobian(cfg, q, leg, cfg.thigh_length, cfg.shank_length)


def trunk_com(cfg: SimConfig, q: np.ndarray) -> np.ndarray:
    """World (x, z) of the trunk CoM [m]: the hip plus the rotated CoM offset."""
    c, s = np.cos(q[2]), np.sin(q[2])
    cx, cz = cfg.trunk_com_offset_x, cfg.trunk_com_offset_z
    return np.array([q[0] + cx * c + cz * s, q[1] - cx * s + cz * c])


def com_position(cfg: SimConfig, q: np.ndarray) -> np.ndarray:
    """Whole-robot CoM (x, z) [m]: the trunk CoM plus both legs' links."""
    total = cfg.trunk_mass * trunk_com(cfg, q)
    for leg in (0, 1):
        pts = leg_points(cfg, q, leg)
        total = total + cfg.thigh_mass * pts['thigh_com'] + cfg.shank_mass * pts['shank_com']
    return total / cfg.total_mass


def com_jacobian(cfg: SimConfig, q: np.ndarray) -> np.ndarray:
    """d(whole-robot CoM)/dq, shape (2, 7)."""
    jac = np.zeros((2, N_Q))
    jac[0, 0] = jac[1, 1] = cfg.trunk_mass
    c, s = np.cos(q[2]), np.sin(q[2])
    cx, cz = cfg.trunk_com_offset_x, cfg.trunk_com_offset_z
    jac[:, 2] = cfg.trunk_mass * np.array([-cx * s + cz * c, -cx * c - cz * s])
    for leg in (0, 1):
        jac += cfg.thigh_mass * _point_jacobian(
            cfg, q, leg, cfg.thigh_com_fraction * cfg.thigh_length, 0.0)
        jac += cfg.shank_mass * _point_jacobian(
            cfg, q, leg, cfg.thigh_length, cfg.shank_com_fraction * cfg.shank_length)
    return jac / cfg.total_mass


def solve_posture(cfg: SimConfig, x: float = 0.0, theta: float = 0.0,
                  foot_x: float = 0.0) -> np.ndarray:
    """
    Posture with both feet on the ground at ``foot_x`` and the CoM at z0.

    Solves, for ``(x_t, z_t, q_hip, q_knee)`` (both legs alike, knee forward):
    foot centre at ``(foot_x, r)``, CoM at ``(foot_x + x, z0)``, pitch ``theta``.
    A pitch offset thus counter-rotates the hips (``q_hip`` changes by about
    ``-theta``) so the feet stay put.

    Returns
    -------
    numpy.ndarray
        ``q`` (7,).

    Raises
    ------
    KinematicsError
        If the leg cannot reach (no solution with ``q_knee > 0``).

    """
    for name, value in (('x', x), ('theta', theta), ('foot_x', foot_x)):
        if not np.isfinite(value):
            raise KinematicsError(f'{name} must be finite, got {value!r}')
    r = cfg.foot_radius
    target = np.array([foot_x + x, cfg.com_height])

    def full(u):
        return np.array([u[0], u[1], theta, u[2], u[3], u[2], u[3]])

    def residual(u):
        q = full(u)
        foot = leg_points(cfg, q, 0)['foot']
        return np.concatenate([foot - np.array([foot_x, r]), com_position(cfg, q) - target])

    hip_h = cfg.com_height - r
    leg = cfg.thigh_length + cfg.shank_length
    half = np.arccos(np.clip(hip_h / leg, -1.0, 1.0))
    guess = np.array([foot_x + x, cfg.com_height, -half - theta, 2.0 * half])
    sol, info, ier, msg = fsolve(residual, guess, full_output=True, xtol=1e-13)
    q = full(sol)
    # Judged by the residual, not by fsolve's step-size flag: with xtol = 1e-13
    # it can report "not making good progress" (ier 5) at a residual of 1e-17.
    if np.max(np.abs(residual(sol))) > 1e-9 or not 0.0 < sol[3] < np.pi:
        raise KinematicsError(
            f'no standing posture for x={x!r}, theta={theta!r}: {msg.strip()}')
    return q


def solve_velocity(cfg: SimConfig, q: np.ndarray, com_velocity: np.ndarray,
                   theta_dot: float, foot_velocity=np.zeros(2)) -> np.ndarray:
    """
    Generalised velocity with given CoM velocity, pitch rate and foot velocity.

    Solves the square linear system (7 equations): each foot centre moves with
    ``foot_velocity`` (2 x 2), the CoM with ``com_velocity`` (2), the pitch
    rate is ``theta_dot`` (1).

    Raises
    ------
    KinematicsError
        If the system is singular (legs stretched).

    """
    rows = [foot_jacobian(cfg, q, 0), foot_jacobian(cfg, q, 1), com_jacobian(cfg, q),
            np.eye(N_Q)[2:3]]
    rhs = np.concatenate([foot_velocity, foot_velocity, com_velocity, [theta_dot]])
    mat = np.vstack(rows)
    if np.linalg.cond(mat) > 1e8:
        raise KinematicsError('leg Jacobian is singular (stretched knee?)')
    return np.linalg.solve(mat, rhs)


def static_joint_torques(cfg: SimConfig, q: np.ndarray, foot_force: np.ndarray) -> np.ndarray:
    """
    Joint torques that balance gravity on the legs and a ground force per foot.

    ``u_j = -sum_p (dp/dq_j) . f_p`` over the forces distal to joint ``j``: the
    ground force ``foot_force`` (x, z) [N] at each foot centre and the link
    weights. URDF convention: torque on the child link about +y.

    Returns
    -------
    numpy.ndarray
        (4,) [N m] in order left hip, left knee, right hip, right knee.

    """
    g = cfg.gravity
    out = np.zeros(4)
    c1 = cfg.thigh_com_fraction * cfg.thigh_length
    c2 = cfg.shank_com_fraction * cfg.shank_length
    for leg in (0, 1):
        ih, ik = LEGS[leg]
        jf = foot_jacobian(cfg, q, leg)
        jt = _point_jacobian(cfg, q, leg, c1, 0.0)
        js = _point_jacobian(cfg, q, leg, cfg.thigh_length, c2)
        w_thigh = np.array([0.0, -cfg.thigh_mass * g])
        w_shank = np.array([0.0, -cfg.shank_mass * g])
        for col, slot in ((ih, 2 * leg), (ik, 2 * leg + 1)):
            out[slot] = -(jf[:, col] @ foot_force + jt[:, col] @ w_thigh
                          + js[:, col] @ w_shank)
    return out
