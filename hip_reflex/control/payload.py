"""
The standing law's online payload estimate: the CoM bias and the holding torque.

A trunk heavier or lighter than the model, or a payload whose CoM is off the
hip axis, biases the estimated CoM ``x`` (the estimator weighs the links with
the model's masses and puts the trunk's CoM at the hip) and needs a steady
hip torque to hold the trunk.  The saturated LQR then comes to rest leaning:
with the tuned gain ``K_x / K_theta ~ 49`` m/rad a bias of 1 mm costs
0.05 rad, and a 3 cm payload offset (a 2.8 cm bias) would need 40 N m of
the 20 N m to cancel (docs/control.md).  Integral action on the pitch alone,
with the tuned ``K``, cannot be faster than poles at about -1 1/s
(:func:`hip_reflex.control.lqr.integral_eigenvalues`) and did not remove
these leans within 3 s (docs/control.md has the numbers).

A continuous filter of ``x`` at rest plus a pitch integral (``b_dot = (x -
b) / T_b``, ``tau_h_dot = -K_theta theta / T_i``) is no faster either (its
best linear poles, at ``T_b = T_i = 2`` s, are at -0.52 1/s) and shifted the
nominal robot's rest after a push by up to 0.09 rad.

This estimate models the payload instead.  With the trunk's CoM at ``c``
in the trunk frame, the true CoM is ``x_true = x + b0 + d(theta)`` with
``d(theta) = p_x cos(theta) + p_z sin(theta)`` (``p = m_trunk c / m``) and
``b0`` what the model's masses misplace, and the trunk's weight pulls on the
hip with ``tau_hold = -m g d(theta)``.  Over a window of ``T = window_time``
in which the robot stands (the Commander STANDING, ``|theta_dot| <
rate_gate``, ``|x_dot| < velocity_gate``, the command unsaturated; it may
wobble) the LIPFM, ``J theta_ddot = tau - tau_hold`` and ``x_ddot = omega^2
x_true - (tau - tau_hold) / (m z0)`` (the torque that holds the payload
pushes nothing on the ground), gives the window's mean holding torque and
mean true CoM,

    mean tau_hold = mean tau - J Delta theta_dot / T,
    mean x_true = (Delta x_dot / T + (mean tau - mean tau_hold) / (m z0)) / omega^2;

``p`` is the least-squares fit of ``-tau_hold / (m g)`` on ``(cos, sin)`` of
the windows' mean pitch (prior ``p_z = 0`` with the weight of
``prior_windows`` windows: a robot that only ever stood upright does not
tell ``p_z``, and one window at a lean split a fore offset into both) and
``b0 = mean x_true - mean x - d(mean theta)``.  The
standing law is the LQR on the corrected state with the weight's torque fed
forward,

    tau = clip(-m g d(theta) - K (x + b0 + d, x_dot + d'(theta) theta_dot, theta, theta_dot)),

which is the plain LQR for ``b0 = p = 0``.  Its terms reach each window's
values with the time constant ``blend_time`` (no torque step); ``|b0| <=
offset_limit``, ``|p| <= offset_limit``.  A window's ``b0`` scatters by
about 0.5 mm on the nominal robot, which the pitch turns into 0.03 rad:
``b0`` follows the windows within 0.1 rad of upright only, and only where
they differ by more than ``offset_deadband``, and the last millimetres are the pitch's integral,
``b_trim_dot = trim_rate theta`` (``|b_trim| <= trim_limit``, added to
``b0``) while the robot is near rest (half the gates): with the tuned gain
the LQR augmented with the pitch integral, whose slowest poles
``trim_rate = 0.01`` m/(rad s) puts at -0.97 +- 0.57j 1/s, the fastest a
fixed ``K`` allows (:func:`hip_reflex.control.lqr.integral_eigenvalues`).
During a primitive, the best effort and stale sensors all is frozen; the
estimate is kept through the Commander's ``reset`` (what it learnt is of the
robot).
"""

from dataclasses import dataclass
import math
from typing import NamedTuple

from hip_reflex.errors import InvalidParameter

__all__ = ['CorrectedState', 'PayloadConfig', 'PayloadEstimate']


@dataclass(frozen=True)
class PayloadConfig:
    """
    Settings of the online payload estimate.

    Attributes
    ----------
    enabled : bool
        Estimate and apply ``b0`` and ``p`` (False: the plain LQR).
    window_time : float
        Length of a standing window [s], > 0.
    blend_time : float
        Time constant with which ``b0`` and ``p`` reach their targets [s], > 0.
    offset_limit : float
        Bound of ``|b0|`` and of ``|p_x|``, ``|p_z|`` [m], > 0.
    prior_windows : float
        Weight of the prior ``p_z = 0`` in windows, > 0 (``p_x``: 0.001).
    offset_deadband : float
        A window's ``b0`` moves its target if it is this far off [m], > 0.
    trim_rate : float
        ``c`` of the trim ``b_trim_dot = -c theta`` [m / (rad s)], > 0.
    trim_limit : float
        Bound of ``|b_trim|`` [m], > 0.
    rate_gate : float
        ``|theta_dot|`` [rad/s] below which the robot stands, > 0.
    velocity_gate : float
        ``|x_dot|`` [m/s] below which the robot stands, > 0.

    """

    enabled: bool = False
    window_time: float = 0.5  # [s]
    blend_time: float = 0.2  # [s]
    offset_limit: float = 0.06  # [m]
    prior_windows: float = 20.0  # [-]
    offset_deadband: float = 0.002  # [m]
    trim_rate: float = 0.01  # [m / (rad s)]
    trim_limit: float = 0.005  # [m]
    rate_gate: float = 0.3  # [rad/s]
    velocity_gate: float = 0.05  # [m/s]

    def __post_init__(self):
        """Validate every field (InvalidParameter names the bad one)."""
        if not isinstance(self.enabled, bool):
            raise InvalidParameter(f'PayloadConfig.enabled must be a bool, got {self.enabled!r}')
        for name in ('window_time', 'blend_time', 'offset_limit', 'prior_windows',
                     'offset_deadband', 'trim_rate', 'trim_limit',
                     'rate_gate', 'velocity_gate'):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value) or value <= 0.0):
                raise InvalidParameter(f'PayloadConfig.{name} must be finite and > 0, '
                                       f'got {value!r}')


#: |mean pitch| [rad] of a window whose ``b0`` counts (at a lean the LIPFM is off).
_UPRIGHT = 0.1


def _clip(value, limit):
    return limit if value > limit else (-limit if value < -limit else value)


class CorrectedState(NamedTuple):
    """The state the standing LQR feeds back: the estimate with the payload's CoM."""

    x: float  # [m]
    x_dot: float  # [m/s]
    theta: float  # [rad]
    theta_dot: float  # [rad/s]


class PayloadEstimate:
    """
    The payload's CoM terms ``b0``, ``p = (p_x, p_z)`` [m] of the standing LQR.

    Parameters
    ----------
    config : PayloadConfig
        Windows, time constants, bounds and gates.

    Attributes
    ----------
    offset : float
        ``b0`` in use, the windows' part plus the trim [m].
    p_x, p_z : float
        ``p`` in use [m].
    windows : int
        Windows so far.

    """

    def __init__(self, config: PayloadConfig):
        if not isinstance(config, PayloadConfig):
            raise InvalidParameter(f'config must be a PayloadConfig, got {config!r}')
        self._config = config
        self.coarse = self.trim = self.p_x = self.p_z = 0.0
        self._target = (0.0, 0.0, 0.0)  # b0 (windows' part), p_x, p_z
        # Normal equations of the fit of p, with the prior p = 0.
        self._normal = [1e-3, 0.0, config.prior_windows]  # A = [[a, b], [b, c]]
        self._rhs = [0.0, 0.0]
        self.windows = 0
        self._clear_window()

    @property
    def offset(self) -> float:
        """Return ``b0`` in use [m]."""
        return self.coarse + self.trim

    def weight(self, theta: float) -> float:
        """Return ``d(theta) = p_x cos(theta) + p_z sin(theta)`` [m]."""
        return self.p_x * math.cos(theta) + self.p_z * math.sin(theta)

    def corrected(self, state) -> CorrectedState:
        """Return the state with the payload's CoM: ``x + b0 + d``, ``x_dot + d' theta_dot``."""
        if not self._config.enabled:  # off, nothing is learnt: no trigonometry on the tick
            return CorrectedState(state.x, state.x_dot, state.theta, state.theta_dot)
        c, s = math.cos(state.theta), math.sin(state.theta)
        d = self.p_x * c + self.p_z * s
        d_rate = (self.p_z * c - self.p_x * s) * state.theta_dot
        return CorrectedState(state.x + self.offset + d, state.x_dot + d_rate, state.theta,
                              state.theta_dot)

    def feedforward(self, theta: float, params) -> float:
        """Return the torque that holds the payload's weight, ``-m g d(theta)`` [N m]."""
        if not self._config.enabled:
            return 0.0
        return -params.mass * params.gravity * self.weight(theta)

    def _clear_window(self):
        self._span = self._sum_x = self._sum_tau = self._sum_theta = 0.0
        self._first = None

    def update(self, dt: float, state, tau: float, saturated: bool, params) -> None:
        """
        Blend towards the targets, and measure a window, with this STANDING tick.

        Parameters
        ----------
        dt : float
            The tick's period [s] (outside ``(0, 1)`` s: no step).
        state : EstimatedState
            The estimate (``x``, ``x_dot``, ``theta``, ``theta_dot``).
        tau : float
            The tick's command [N m].
        saturated : bool
            The command was at the torque limit (no window then).
        params : LipfmParams
            The model in use (``m``, ``z0``, ``omega``, ``J``, ``g``).

        """
        cfg = self._config
        if not cfg.enabled or not 0.0 < dt < 1.0:
            return
        step = min(dt / cfg.blend_time, 1.0)
        target = self._target
        self.coarse += step * (target[0] - self.coarse)
        self.p_x += step * (target[1] - self.p_x)
        self.p_z += step * (target[2] - self.p_z)
        if not (math.isfinite(state.x) and math.isfinite(state.theta) and math.isfinite(tau)):
            self._clear_window()
            return
        if (not saturated and abs(state.theta_dot) < 0.5 * cfg.rate_gate
                and abs(state.x_dot) < 0.5 * cfg.velocity_gate):
            self.trim = _clip(self.trim + cfg.trim_rate * state.theta * dt, cfg.trim_limit)
        if (saturated or not abs(state.theta_dot) < cfg.rate_gate
                or not abs(state.x_dot) < cfg.velocity_gate):
            self._clear_window()
            return
        if self._first is None:  # the window's velocities are taken at its ends
            self._first = (state.x_dot, state.theta_dot)
            return
        self._span += dt
        self._sum_x += state.x * dt
        self._sum_tau += tau * dt
        self._sum_theta += state.theta * dt
        if self._span >= cfg.window_time:
            self._close_window(state, params)

    def _close_window(self, state, params):
        """Fit ``p`` and ``b0`` to the window that just ended."""
        cfg = self._config
        span = self._span
        mean_tau = self._sum_tau / span
        hold = mean_tau - params.inertia * (state.theta_dot - self._first[1]) / span
        x_true = ((state.x_dot - self._first[0]) / span
                  + (mean_tau - hold) / (params.mass * params.com_height)) / params.omega ** 2
        theta = self._sum_theta / span
        c, s = math.cos(theta), math.sin(theta)
        y = -hold / (params.mass * params.gravity)  # d(theta) of this window
        a = self._normal
        a[0] += c * c
        a[1] += c * s
        a[2] += s * s
        self._rhs[0] += c * y
        self._rhs[1] += s * y
        det = a[0] * a[2] - a[1] * a[1]
        p_x = _clip((a[2] * self._rhs[0] - a[1] * self._rhs[1]) / det, cfg.offset_limit)
        p_z = _clip((a[0] * self._rhs[1] - a[1] * self._rhs[0]) / det, cfg.offset_limit)
        b0 = _clip(x_true - self._sum_x / span - y, cfg.offset_limit)
        coarse = self._target[0]
        if abs(theta) < _UPRIGHT and abs(b0 - (coarse + self.trim)) > cfg.offset_deadband:
            coarse = _clip(b0 - self.trim, cfg.offset_limit)
        self._target = (coarse, p_x, p_z)
        self.windows += 1
        self._clear_window()
