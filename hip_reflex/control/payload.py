"""
The standing law's payload estimate: an observer of the hold torque and the CoM offset.

A trunk heavier or lighter than the model, or a payload whose CoM is off the
hip axis, biases the estimated CoM ``x`` (the estimator weighs the links with
the model's masses and puts the trunk's CoM at the hip) and needs a steady
hip torque to hold the trunk.  The saturated LQR then comes to rest leaning:
with the tuned gain ``K_x / K_theta ~ 49`` m/rad a bias of 1 mm costs
0.05 rad, and a 3 cm payload offset (a 2.8 cm bias) would need 40 N m of
the 20 N m to cancel.  Integral action on the pitch alone, with the tuned
``K``, cannot be faster than poles at about -1 1/s
(:func:`hip_reflex.control.lqr.integral_eigenvalues`; docs/control.md,
section 7, has what else was tried).

The payload (paper section 3's LIPFM plus what it leaves out): the true CoM
is ``x_true = x + b + d(theta) - d(0)`` and the trunk's weight pulls on the
hip with ``-m g d(theta)``, ``d = p_x cos(theta) + p_z sin(theta)`` (``p`` the
trunk CoM's offset from the hip, fore and up, times ``m_trunk / m``; ``b``
the CoM offset at the upright).  Two observers:

* **the hold**, on the trunk's rate, a double pole: ``J theta_ddot = tau + m g
  d``, with ``d`` its disturbance state (``v_hat_dot = (tau + m g d_hat) / J +
  2 p e``, ``d_hat_dot = p^2 J e / (m g)``, ``e = theta_dot - v_hat``, ``p =
  bandwidth``);
* **the CoM**, on the angular momentum about the feet over ``m z0``, ``w =
  x_dot + J theta_dot / (m z0)``, whose rate ``omega^2 x_true = omega^2 (x + b
  + p_x (cos - 1) + p_z sin)`` holds no torque: a Kalman filter of ``(w, b,
  p_z)`` (:meth:`PayloadEstimate._filter`), ``b`` and ``p_z`` random walks.
  ``p_z`` is told from ``b`` by the pitch it comes with.  ``w`` is measured
  with the model's ``J / (m z0)``: a model off by a fraction ``e`` of it
  puts ``e J theta_dot / (m z0)`` into ``w`` while the trunk turns, so that
  is added to the measurement's standard deviation
  (``inertia_ratio_error``, ``e``).

The hold's observer is ``_START_GAIN`` times faster at the first sample, down
to 1 over ``settle_time``, as a Kalman gain falls from a wide prior (the
offset starts from the rest instead).

Why ``p_z`` is observed on the CoM, not on the hold: a CoM above the hip makes
``x`` move with the pitch, and with the tuned gain the upright is stable only
while the estimate of ``p_z`` is within about 2.4 cm under to 4.7 cm over the
truth (the loop linearised at the upright, docs/control.md section 7).  A
least-squares fit of ``d_hat`` on the pitch (the first version) rests on the
torque model; on the simulated robot with several model errors at once it
took the wrong sign (-0.036 m for +0.039 m, one traced Monte Carlo draw) and
the robot fell while standing.  ``p_x = (d_hat - p_z sin) / cos``.

The standing law is the LQR about that rest, ``tau = tau_h + clip(-K (x_true,
x_dot_true, theta, theta_dot), +-(tau_max - |tau_h|))`` with ``tau_h = -m g
d(theta)`` (:func:`hip_reflex.control.lqr.saturated_law`): the plain LQR for
a robot without a payload, offset-free with one.  The Commander plans and
detects on the same corrected CoM, and a primitive gets what the hold
leaves of the torque.

A push is no payload: the observer sees its velocity step as a short, large
disturbance until the detector fires.  On a push event
(:meth:`PayloadEstimate.rewind`) the estimate goes back to what it was
``rewind`` seconds before the event and is frozen until the robot has been
back at rest (the rate gates) for ``release_time``; the best effort and
stale sensors restart it.  It outlives the Commander's ``reset`` (what it
learnt is of the robot).

At start-up the observer has seen nothing.  A robot that starts at rest
(``|x_dot|``, ``|theta_dot|`` below the gates, ``|theta|`` small: the
simulator's reset, a robot lowered from its gantry) has its CoM over the
feet, so with ``rest_start`` the first estimate is ``b = -x``.  Until
``settle_time`` has passed the online identification is not fed and a push
does not freeze the estimate.
"""

from collections import deque
from dataclasses import dataclass
import math
from typing import NamedTuple, Optional

from hip_reflex.errors import InvalidParameter
from hip_reflex.model.lipfm import LipfmState

__all__ = ['CorrectedState', 'PayloadConfig', 'PayloadEstimate']


@dataclass(frozen=True)
class PayloadConfig:
    """
    Settings of the online payload estimate.

    Attributes
    ----------
    enabled : bool
        Estimate and apply ``b`` and ``tau_h`` (False: the plain LQR).
    bandwidth : float
        The hold observer's double pole is at ``-bandwidth`` [1/s], > 0.
    offset_bandwidth : float
        Bandwidth of the CoM filter's ``(w, b)`` pair [1/s], > 0: ``b``'s drift
        density is ``r_c (offset_bandwidth / omega)^4``, ``r_c = momentum_noise^2 dt``
        (a double integrator's Kalman poles are at ``omega (q / r_c)^(1/4)``).
    momentum_noise : float
        Standard deviation of the measured ``w`` per tick [m/s], > 0.
    momentum_drift : float
        Drift density of ``w``'s model, what ``omega^2 x_true`` leaves out
        [m/s^(3/2)], > 0.
    inertia_ratio_error : float
        Relative uncertainty ``e`` of the model's ``J / (m z0)`` [-], >= 0: the
        measured ``w`` has the standard deviation ``sqrt(momentum_noise^2 +
        (e J theta_dot / (m z0))^2)``, so the filter trusts it less while the
        trunk turns.  0: the model is exact.
    offset_prior : float
        Standard deviation of the first ``b`` [m], > 0.
    slope_prior : float
        Standard deviation of the first ``p_z`` (mean 0) [m], > 0.
    slope_drift : float
        Drift density of ``p_z`` [m/s^(1/2)], > 0.
    offset_limit : float
        Bound of ``|b|``, ``|p_x|``, ``|p_z|`` [m], > 0.
    hold_limit : float
        Bound of ``|tau_h|`` as a fraction of the torque limit, in (0, 1].
    rewind : float
        On a push event, the estimate from this long before the event [s], > 0.
    settle_time : float
        From the first sample, the time the estimate learns before it feeds
        the identification and freezes on a push [s], > 0.
    release_time : float
        After a push, the time at rest before it observes again [s], > 0.
    rest_start : bool
        A first sample at rest reads its ``x`` as the offset (``b = -x``).
    rate_gate : float
        ``|theta_dot|`` [rad/s] below which the robot is at rest, > 0.
    velocity_gate : float
        ``|x_dot|`` [m/s] below which the robot is at rest, > 0.
    pitch_gate : float
        ``|theta|`` [rad] beyond which nothing is observed (the LIPFM is
        linearised at the upright), > 0.

    """

    enabled: bool = False
    bandwidth: float = 8.0  # [1/s]
    offset_bandwidth: float = 5.6  # [1/s]
    momentum_noise: float = 3e-3  # [m/s]
    momentum_drift: float = 0.01  # [m/s^(3/2)]
    inertia_ratio_error: float = 0.6  # [-]
    offset_prior: float = 0.002  # [m]
    slope_prior: float = 0.01  # [m]
    slope_drift: float = 3.2e-3  # [m/s^(1/2)]
    offset_limit: float = 0.06  # [m]
    hold_limit: float = 0.5  # [-]
    rewind: float = 0.1  # [s]
    settle_time: float = 1.0  # [s]
    release_time: float = 0.3  # [s]
    rest_start: bool = True
    rate_gate: float = 0.3  # [rad/s]
    velocity_gate: float = 0.05  # [m/s]
    pitch_gate: float = 0.3  # [rad]

    def __post_init__(self):
        """Validate every field (InvalidParameter names the bad one)."""
        for name in ('enabled', 'rest_start'):
            if not isinstance(getattr(self, name), bool):
                raise InvalidParameter(f'PayloadConfig.{name} must be a bool, '
                                       f'got {getattr(self, name)!r}')
        positive = ('bandwidth', 'offset_bandwidth', 'momentum_noise', 'momentum_drift',
                    'offset_prior', 'slope_prior', 'slope_drift', 'offset_limit',
                    'hold_limit', 'rewind', 'settle_time', 'release_time',
                    'rate_gate', 'velocity_gate', 'pitch_gate')
        for name in positive + ('inertia_ratio_error',):
            value = getattr(self, name)
            strict = name in positive
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value) or value < 0.0 or (strict and value == 0.0)):
                raise InvalidParameter(f'PayloadConfig.{name} must be finite and '
                                       f'{">" if strict else ">="} 0, got {value!r}')
        if self.hold_limit > 1.0:
            raise InvalidParameter(f'PayloadConfig.hold_limit must be <= 1, '
                                   f'got {self.hold_limit!r}')


def _clip(value, limit):
    return limit if value > limit else (-limit if value < -limit else value)


#: ``|theta|`` [rad] of a first sample that ``rest_start`` reads as upright.
_UPRIGHT = 0.1

#: The observer's bandwidth at the first sample, in ``bandwidth``; down to 1 over
#: ``settle_time`` (a Kalman filter's gain falls the same way from a wide prior).
_START_GAIN = 3.0

#: Longest gap between two observed ticks [s]; after a longer one the observer restarts.
_MAX_GAP = 0.02

#: Spacing of the kept estimates that :meth:`PayloadEstimate.rewind` goes back to [s].
_HISTORY_STEP = 0.01


class CorrectedState(NamedTuple):
    """The state the standing LQR feeds back: the estimate with the payload's CoM."""

    x: float  # [m]
    x_dot: float  # [m/s]
    theta: float  # [rad]
    theta_dot: float  # [rad/s]


class PayloadEstimate:
    """
    The standing law's payload observer: ``b``, ``p_x``, ``p_z`` [m].

    Parameters
    ----------
    config : PayloadConfig
        Bandwidths, bounds, rewind and gates.

    Attributes
    ----------
    offset : float
        ``b``, where the CoM is off the estimate's ``x`` at the upright [m].
    p_x, p_z : float
        The trunk CoM's offset from the hip, fore and up, times ``m_trunk / m``
        [m]: ``d(theta) = p_x cos(theta) + p_z sin(theta)``.

    """

    def __init__(self, config: PayloadConfig):
        if not isinstance(config, PayloadConfig):
            raise InvalidParameter(f'config must be a PayloadConfig, got {config!r}')
        self._config = config
        self.offset = self.p_x = self.p_z = 0.0
        self._weight = 0.0  # m g of the model observed with [N]
        self._v = None  # the observer's (w, theta_dot); None: restart on the next tick
        self._last = None  # stamp of the last observed tick [s]
        self._tau = 0.0  # the last standing command [N m]
        self._started = False  # observed a first tick
        self._held = None  # after a push: since when it was last not at rest [s]
        self._since = None  # stamp of the first sample [s]
        self._history = deque(maxlen=int(math.ceil(config.rewind / _HISTORY_STEP)) + 2)
        self._d = 0.0  # the observer's d(theta) of this tick [m]
        # The CoM filter's covariance of (w, b, p_z) [(m/s)^2, m^2, m^2 and products],
        # and its noise variances per tick or per second (fixed with the config).
        self._cov = [[0.0, 0.0, 0.0], [0.0, config.offset_prior ** 2, 0.0],
                     [0.0, 0.0, config.slope_prior ** 2]]
        self._r_w = config.momentum_noise ** 2
        self._q_w = config.momentum_drift ** 2
        self._q_z = config.slope_drift ** 2

    @property
    def hold(self) -> float:
        """Return the torque that holds the trunk at the upright, ``-m g p_x`` [N m]."""
        return self.hold_at(0.0)

    def settled(self, now: float) -> bool:
        """
        Return whether the estimate has had ``settle_time`` since its first sample.

        Off: always.  Until then the online identification is not fed: the
        hold the observer has not learnt yet would read as a torque gain.
        """
        if not self._config.enabled:
            return True
        return self._since is not None and now - self._since >= self._config.settle_time

    def hold_at(self, theta: float) -> float:
        """Return the torque that holds the trunk at pitch ``theta``, ``-m g d(theta)`` [N m]."""
        if not (self.p_x or self.p_z):
            return 0.0
        return -self._weight * (self.p_x * math.cos(theta) + self.p_z * math.sin(theta))

    def corrected(self, state) -> CorrectedState:
        """Return the state about the CoM: ``x + b + d(theta) - d(0)``, its rate."""
        p_x, p_z = self.p_x, self.p_z
        if not (p_x or p_z):
            return CorrectedState(state.x + self.offset, state.x_dot, state.theta,
                                  state.theta_dot)
        c, s = math.cos(state.theta), math.sin(state.theta)
        return CorrectedState(state.x + self.offset + p_x * (c - 1.0) + p_z * s,
                              state.x_dot + (p_z * c - p_x * s) * state.theta_dot,
                              state.theta, state.theta_dot)

    def stable_offset(self, state, omega: float) -> float:
        """Return ``S = omega x + x_dot`` [m/s] of :meth:`corrected` (paper Eq. 6)."""
        c = self.corrected(state)
        return omega * c.x + c.x_dot

    def lipfm_state(self, state) -> LipfmState:
        """Return :meth:`corrected` as a LipfmState (what a plan starts from)."""
        return LipfmState(*self.corrected(state))

    def _at_rest(self, state):
        cfg = self._config
        return abs(state.x_dot) < cfg.velocity_gate and abs(state.theta_dot) < cfg.rate_gate

    def start(self, state) -> None:
        """
        Take the first sample (no-op after it): at rest and upright, ``b = -x``.

        A robot that starts at rest has its CoM over the feet (``rest_start``);
        the detector asks before the first command (:meth:`Commander.com_offset_for`).
        """
        if self._started or state is None:
            return
        cfg = self._config
        if not (cfg.enabled and math.isfinite(state.x) and math.isfinite(state.x_dot)
                and math.isfinite(state.theta) and math.isfinite(state.theta_dot)):
            return
        self._started = True
        self._since = state.stamp
        if cfg.rest_start and self._at_rest(state) and abs(state.theta) < _UPRIGHT:
            self.offset = _clip(-state.x, cfg.offset_limit)
            self._keep(state.stamp)

    def observe(self, now: float, state, params) -> None:
        """
        Update the estimate with this STANDING tick's state, before its command.

        Parameters
        ----------
        now : float
            The tick's time [s].
        state : EstimatedState
            The estimate (``x``, ``x_dot``, ``theta``, ``theta_dot``).
        params : LipfmParams
            The model in use (``m``, ``z0``, ``omega``, ``J``, ``g``, ``tau_max``).

        """
        cfg = self._config
        if not cfg.enabled:
            return
        values = (state.x, state.x_dot, state.theta, state.theta_dot)
        if not all(math.isfinite(v) for v in values) or abs(state.theta) > cfg.pitch_gate:
            self._v = None
            return
        self.start(state)
        if self._held is not None:  # a push: frozen until back at rest for release_time
            if not self._at_rest(state):
                self._held = now
                return
            if now - self._held < cfg.release_time:
                return
            self._held, self._v = None, None
        self._weight = params.mass * params.gravity
        m_z0 = params.mass * params.com_height
        # The angular momentum about the feet over m z0, w = x_dot + J theta_dot / (m z0):
        # w_dot = omega^2 x_true holds no torque, so b is observed without the hold.
        w = state.x_dot + params.inertia * state.theta_dot / m_z0
        dt = None if self._last is None else now - self._last
        if dt == 0.0 and self._v is not None:  # the same tick again (a held sample)
            return
        self._last = now
        if (self._v is None or dt is None or not 0.0 < dt <= _MAX_GAP
                or abs(self._tau) >= params.tau_max):  # saturated: the torque is not known
            self._v = [w, state.theta_dot]
            self._remeasured()
            self._keep(now)
            return
        theta = state.theta
        c, s = math.cos(theta), math.sin(theta)
        spread = cfg.inertia_ratio_error * params.inertia * state.theta_dot / m_z0
        self._filter(dt, w, state.x, c, s, params.omega, spread)
        p = cfg.bandwidth
        if now - self._since < cfg.settle_time:  # nothing known yet: faster at first
            p *= 1.0 + (_START_GAIN - 1.0) * (1.0 - (now - self._since) / cfg.settle_time)
        error = state.theta_dot - self._v[1]
        self._v[1] += dt * ((self._tau + self._weight * self._d) / params.inertia
                            + 2.0 * p * error)
        limit = min(cfg.offset_limit, cfg.hold_limit * params.tau_max / self._weight)
        self._d = _clip(self._d + dt * p * p * params.inertia * error / self._weight, limit)
        self.p_x = _clip((self._d - self.p_z * s) / c, limit)
        self._keep(now)

    def _remeasured(self):
        """Restart the CoM filter's ``w`` from its measurement (its error: the noise)."""
        cov = self._cov
        cov[0][0], cov[0][1], cov[0][2] = self._r_w, 0.0, 0.0
        cov[1][0] = cov[2][0] = 0.0

    def _filter(self, dt, w, x, c, s, omega, spread):
        """
        One step of the CoM's Kalman filter of ``(w, b, p_z)``, measured ``w``.

        ``w_dot = omega^2 (x + b + p_x (c - 1) + p_z s)`` (Euler over ``dt``; ``x``
        and the pitch are the tick's inputs), ``b`` and ``p_z`` random walks.
        The measurement's variance is ``momentum_noise^2 + spread^2`` (``spread``
        [m/s]: what the model's ``J / (m z0)`` may put into ``w`` this tick).
        Written out for three states, by hand: this pure-Python step takes
        about 1.6 us, the same step with numpy's small-array calls about 23 us
        (``timeit``, 2026-12-17), and it runs at 1 kHz.
        """
        cfg = self._config
        cov = self._cov
        om2 = omega * omega
        g_b, g_z = dt * om2, dt * om2 * s  # d w(t + dt) / d (b, p_z)
        self._v[0] += dt * om2 * (x + self.offset + self.p_x * (c - 1.0) + self.p_z * s)
        r = self._r_w
        # The prediction F P F^T + Q, F = [[1, g_b, g_z], [0, 1, 0], [0, 0, 1]].
        p01 = cov[0][1] + g_b * cov[1][1] + g_z * cov[1][2]
        p02 = cov[0][2] + g_b * cov[1][2] + g_z * cov[2][2]
        p00 = (cov[0][0] + g_b * (cov[0][1] + p01) + g_z * (cov[0][2] + p02)
               + self._q_w * dt)
        p11 = cov[1][1] + r * dt * dt * (cfg.offset_bandwidth / omega) ** 4
        p12 = cov[1][2]
        p22 = cov[2][2] + self._q_z * dt
        # The update with the measured w: gain k = P h / (h^T P h + r_w), h = (1, 0, 0).
        inv = 1.0 / (p00 + r + spread * spread)
        k0, k1, k2 = p00 * inv, p01 * inv, p02 * inv
        error = w - self._v[0]
        self._v[0] += k0 * error
        self.offset = _clip(self.offset + k1 * error, cfg.offset_limit)
        self.p_z = _clip(self.p_z + k2 * error, cfg.offset_limit)
        q01, q02, q12 = p01 - k1 * p00, p02 - k2 * p00, p12 - k1 * p02
        cov[0][0], cov[0][1], cov[0][2] = p00 - k0 * p00, q01, q02
        cov[1][0], cov[1][1], cov[1][2] = q01, p11 - k1 * p01, q12
        cov[2][0], cov[2][1], cov[2][2] = q02, q12, p22 - k2 * p02

    def _keep(self, now):
        history = self._history
        if not history or now - history[-1][0] >= _HISTORY_STEP:
            history.append((now, self.offset, self.p_x, self.p_z, self._d))

    def commanded(self, tau: Optional[float]) -> None:
        """
        Record this tick's command, the next tick's observer input [N m].

        None (or not finite): the torque is not the Commander's (stale sensors, the
        best effort); the observer restarts when it is again.
        """
        if tau is not None and math.isfinite(tau):
            self._tau = tau
        else:
            self._v = None

    def rewind(self, stamp: float) -> None:
        """
        Go back to the estimate of ``rewind`` before a push at ``stamp`` [s].

        The observer restarts from the measured rates on the next observed tick.
        """
        self._v = None
        if self.settled(stamp):  # (before: still learning what it holds)
            self._held = stamp
        target = stamp - self._config.rewind
        kept = None
        for entry in self._history:
            if entry[0] <= target:
                kept = entry
        if kept is None and self._history:
            kept = self._history[0]
        if kept is not None:
            _, self.offset, self.p_x, self.p_z, self._d = kept
            self._history.clear()
            self._history.append(kept)
