"""
Series elastic actuator (SEA) model and its torque-bandwidth measurement.

Per joint (values reflected to the joint side), with spring deflection
``delta = q_m - q_j``::

    J_m q_m'' = u - tau_s,         tau_s = k delta + d delta'      (spring)
    u = clip(tau_ref + kp (tau_ref - k delta) - kd k delta', +-u_max)
    tau_ref = clip(command, +-tau_max)

The joint (link side, simulated by PyBullet) receives ``tau_s``; the measured
joint effort is ``tau_s``. Over one physics step the joint velocity ``q_j'`` is
held constant (PyBullet integrates the links with a constant applied torque),
so ``delta`` obeys a linear ODE with constant input. It is integrated *exactly*
with a matrix exponential (zero-order hold) instead of explicit substeps:
unconditionally stable for any stiffness and cheap (one 3x3 product per joint).
If the motor torque saturates at the start of a step, the open-loop dynamics
with ``u = +-u_max`` are used for that step.

In ``ideal`` mode the joint torque equals the command clipped to ``tau_max``.
"""

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq

from sim_bridge.config import SeaParams


def _zoh_matrices(a: np.ndarray, b: np.ndarray, dt: float):
    """
    Discretise ``s' = a s + b w`` (w constant) over ``dt``.

    Returns ``(phi, avg)``, both (3, 3) acting on ``[s; w]``: ``phi`` gives the
    augmented state at ``dt``; ``avg`` its mean over the step.
    """
    m = np.zeros((3, 3))
    m[:2, :2] = a
    m[:2, 2] = b
    big = np.zeros((6, 6))
    big[:3, :3] = m
    big[:3, 3:] = np.eye(3)
    e = expm(big * dt)
    return e[:3, :3], e[:3, 3:] / dt


def _loop_matrices(p: SeaParams):
    """Continuous (a, b) of the closed torque loop (input tau_ref) and open loop (u)."""
    j, k, d = p.motor_inertia, p.stiffness, p.damping
    a_cl = np.array([[0.0, 1.0], [-(1.0 + p.kp) * k / j, -(d + p.kd * k) / j]])
    b_cl = np.array([0.0, (1.0 + p.kp) / j])
    a_ol = np.array([[0.0, 1.0], [-k / j, -d / j]])
    b_ol = np.array([0.0, 1.0 / j])
    return (a_cl, b_cl), (a_ol, b_ol)


class ActuatorBank:
    """
    A set of joint actuators (SEA or ideal) stepped together.

    The per-step work is done on plain Python floats: for four joints that is
    several times faster than numpy's per-call overhead (the plant must run
    at >= 20x real time).

    Parameters
    ----------
    params : sequence of SeaParams
        One per joint, in joint order.
    time_step : float
        Physics step [s].
    mode : str
        ``'sea'`` or ``'ideal'``.

    """

    def __init__(self, params: Sequence[SeaParams], time_step: float, mode: str = 'sea'):
        if mode not in ('sea', 'ideal'):
            raise ValueError(f"actuator mode must be 'sea' or 'ideal', got {mode!r}")
        if not np.isfinite(time_step) or time_step <= 0.0:
            raise ValueError(f'time_step must be > 0, got {time_step!r}')
        self.params = tuple(params)
        self.mode = mode
        self.time_step = float(time_step)
        n = len(self.params)
        self._n = n
        self.torque_limit = np.array([p.torque_limit for p in self.params])  # [N m]
        self.motor_torque_limit = np.array([p.motor_torque_limit for p in self.params])
        self.stiffness = np.array([p.stiffness for p in self.params])  # [N m/rad]
        self.damping = np.array([p.damping for p in self.params])  # [N m s/rad]
        # Rows map [delta, delta_dot, w] to [delta(dt), delta_dot(dt), mean tau_s];
        # w = tau_ref (closed loop) or the saturated motor torque (open loop).
        self._coef = []
        for p in self.params:
            rows = []
            for a, b in _loop_matrices(p):
                phi, avg = _zoh_matrices(a, b, self.time_step)
                tau_row = p.stiffness * avg[0] + p.damping * avg[1]
                rows.append(tuple(float(v) for v in
                                  (*phi[0], *phi[1], *tau_row)))
            self._coef.append((p.torque_limit, p.motor_torque_limit, p.stiffness,
                               p.damping, 1.0 + p.kp, p.kp * p.stiffness,
                               p.kd * p.stiffness, rows[0], rows[1]))
        self._qm = [0.0] * n  # [rad] motor positions q_m
        self._vm = [0.0] * n  # [rad/s]
        self._applied = [0.0] * n  # [N m] torque applied over the last step
        self._u = [0.0] * n  # [N m] motor torque over the last step

    @property
    def motor_position(self) -> np.ndarray:
        """Motor positions q_m (joint side) [rad]."""
        return np.array(self._qm)

    @property
    def motor_velocity(self) -> np.ndarray:
        """Motor velocities [rad/s]."""
        return np.array(self._vm)

    @motor_velocity.setter
    def motor_velocity(self, value) -> None:
        self._vm = [float(v) for v in value]

    @property
    def last_applied(self) -> np.ndarray:
        """Joint torque applied over the last step [N m]."""
        return np.array(self._applied)

    @property
    def last_motor_torque(self) -> np.ndarray:
        """Motor torque u (after saturation) over the last step [N m]."""
        return np.array(self._u)

    def reset(self, joint_position, joint_velocity, preload_torque=None) -> None:
        """
        Put the motors at rest relative to the joints with a given spring torque.

        ``delta = preload / k``, ``delta' = 0``; in ideal mode the preload is
        only remembered as the last applied torque.
        """
        qj = [float(v) for v in joint_position]
        vj = [float(v) for v in joint_velocity]
        pre = [0.0] * self._n if preload_torque is None else [float(v) for v in preload_torque]
        self._qm = [q + t / c[2] for q, t, c in zip(qj, pre, self._coef)]
        self._vm = vj
        self._applied = list(pre)
        self._u = list(pre)

    def reference(self, command) -> np.ndarray:
        """Torque reference tau_ref = clip(command, +-torque_limit) [N m]."""
        return np.clip(command, -self.torque_limit, self.torque_limit)

    def step(self, command, joint_position, joint_velocity) -> np.ndarray:
        """
        Advance the actuators by one step; return the joint torque to apply [N m].

        The returned torque is the mean spring torque over the step (SEA) or
        the clipped command (ideal). ``joint_position``/``joint_velocity`` are
        the link-side joint states at the start of the step.
        """
        return np.array(self.step_list(command, joint_position, joint_velocity))

    def step_list(self, command, joint_position, joint_velocity) -> list:
        """Do the same as :meth:`step`, returning a list of floats (the fast path)."""
        dt = self.time_step
        applied = []
        motor = []
        if self.mode == 'ideal':
            for cmd, c in zip(command, self._coef):
                lim = c[0]
                ref = lim if cmd > lim else (-lim if cmd < -lim else float(cmd))
                applied.append(ref)
            self._applied = applied
            self._u = list(applied)
            return applied
        qm_new, vm_new = [], []
        for i, c in enumerate(self._coef):
            lim, umax, k, _, one_kp, kp_k, kd_k, row_cl, row_ol = c
            cmd = command[i]
            ref = lim if cmd > lim else (-lim if cmd < -lim else float(cmd))
            qj = joint_position[i]
            vj = joint_velocity[i]
            d = self._qm[i] - qj
            dd = self._vm[i] - vj
            u = one_kp * ref - kp_k * d - kd_k * dd
            if u > umax or u < -umax:
                u = umax if u > 0.0 else -umax
                w, r = u, row_ol
            else:
                w, r = ref, row_cl
            qm_new.append(qj + vj * dt + r[0] * d + r[1] * dd + r[2] * w)
            vm_new.append(vj + r[3] * d + r[4] * dd + r[5] * w)
            applied.append(r[6] * d + r[7] * dd + r[8] * w)
            motor.append(u)
        self._qm, self._vm = qm_new, vm_new
        self._applied = applied
        self._u = motor
        return applied

    def measured_torque(self, joint_position, joint_velocity) -> np.ndarray:
        """Return the spring torque now, ``k delta + d delta'`` [N m] (ideal: last applied)."""
        if self.mode == 'ideal':
            return np.array(self._applied)
        return np.array([c[2] * (qm - q) + c[3] * (vm - v) for c, qm, vm, q, v in
                         zip(self._coef, self._qm, self._vm, joint_position,
                             joint_velocity)])


@dataclass(frozen=True)
class TorqueBandwidth:
    """
    Locked-joint torque response of one SEA.

    Attributes
    ----------
    bandwidth_hz : float
        -3 dB frequency of the small-signal sine response [Hz].
    rise_time_s : float
        10-90 % rise time of the step response [s].
    overshoot : float
        Step overshoot as a fraction of the step.
    settling_error : float
        |tau - step| / step at the end of the step record.
    step_amplitude : float
        Step size [N m].

    """

    bandwidth_hz: float
    rise_time_s: float
    overshoot: float
    settling_error: float
    step_amplitude: float


def locked_step_response(params: SeaParams, amplitude: float, duration: float = 0.2,
                         time_step: float = 0.001):
    """
    Spring torque (measured each step) after a command step, joint locked.

    Returns ``(t, tau)`` arrays; ``tau[0]`` is the torque before the step.
    """
    bank = ActuatorBank([params], time_step, 'sea')
    bank.reset([0.0], [0.0])
    n = int(round(duration / time_step))
    zero = np.zeros(1)
    tau = np.empty(n + 1)
    tau[0] = bank.measured_torque(zero, zero)[0]
    cmd = np.array([amplitude])
    for i in range(n):
        bank.step(cmd, zero, zero)
        tau[i + 1] = bank.measured_torque(zero, zero)[0]
    return np.arange(n + 1) * time_step, tau


def locked_sine_gain(params: SeaParams, frequency_hz: float, amplitude: float,
                     time_step: float = 0.001) -> float:
    """
    Amplitude ratio |tau| / |command| for a sine command, joint locked.

    Simulates 0.1 s of settling plus at least 3 periods, then fits
    ``a sin + b cos + c`` to the measured spring torque by least squares.
    """
    if not np.isfinite(frequency_hz) or frequency_hz <= 0.0:
        raise ValueError(f'frequency_hz must be > 0, got {frequency_hz!r}')
    bank = ActuatorBank([params], time_step, 'sea')
    bank.reset([0.0], [0.0])
    settle = 0.1
    record = max(3.0 / frequency_hz, 0.1)
    n = int(round((settle + record) / time_step))
    zero = np.zeros(1)
    t = np.arange(1, n + 1) * time_step
    w = 2.0 * np.pi * frequency_hz
    cmd = amplitude * np.sin(w * (t - time_step))
    tau = np.empty(n)
    buf = np.empty(1)
    for i in range(n):
        buf[0] = cmd[i]
        bank.step(buf, zero, zero)
        tau[i] = bank.measured_torque(zero, zero)[0]
    keep = t > settle
    # Compare with the command sampled at the same instants (removes the
    # half-step ZOH delay from the gain only through the fit of phase).
    tk = t[keep] - time_step
    basis = np.stack([np.sin(w * tk), np.cos(w * tk), np.ones_like(tk)], axis=1)
    coef, *_ = np.linalg.lstsq(basis, tau[keep], rcond=None)
    return float(np.hypot(coef[0], coef[1]) / amplitude)


def measure_torque_bandwidth(params: SeaParams, time_step: float = 0.001,
                             step_fraction: float = 0.5,
                             sine_fraction: float = 0.1) -> TorqueBandwidth:
    """
    Measure the locked-joint torque bandwidth and step response of one SEA.

    Parameters
    ----------
    params : SeaParams
        The actuator.
    time_step : float
        Control/physics step [s].
    step_fraction : float
        Step size as a fraction of ``params.torque_limit``.
    sine_fraction : float
        Sine amplitude (small signal, no saturation) as a fraction of the limit.

    Returns
    -------
    TorqueBandwidth

    """
    amp = step_fraction * params.torque_limit
    t, tau = locked_step_response(params, amp, 0.3, time_step)
    y = tau / amp
    t10 = _first_crossing(t, y, 0.1)
    t90 = _first_crossing(t, y, 0.9)
    overshoot = max(0.0, float(np.max(y)) - 1.0)
    settling = float(abs(y[-1] - 1.0))
    sine_amp = sine_fraction * params.torque_limit
    nyquist = 0.5 / time_step

    def gain_db(f):
        return 20.0 * np.log10(locked_sine_gain(params, f, sine_amp, time_step)) + 3.0103

    grid = np.geomspace(2.0, 0.8 * nyquist, 25)
    prev = grid[0]
    if gain_db(prev) < 0.0:
        raise ValueError('SEA gain is below -3 dB already at 2 Hz')
    bandwidth = float('nan')
    for f in grid[1:]:
        if gain_db(f) < 0.0:
            bandwidth = brentq(gain_db, prev, f, xtol=0.01)
            break
        prev = f
    if not np.isfinite(bandwidth):
        raise ValueError(f'SEA bandwidth above {0.8 * nyquist:.0f} Hz (not resolved)')
    return TorqueBandwidth(bandwidth_hz=float(bandwidth), rise_time_s=t90 - t10,
                           overshoot=overshoot, settling_error=settling,
                           step_amplitude=amp)


def _first_crossing(t: np.ndarray, y: np.ndarray, level: float) -> float:
    idx = np.nonzero(y >= level)[0]
    if idx.size == 0:
        raise ValueError(f'step response never reaches {level:.0%} of the step')
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    return float(t[i - 1] + (level - y[i - 1]) * (t[i] - t[i - 1]) / (y[i] - y[i - 1]))
