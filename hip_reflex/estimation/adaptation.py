"""
Online identification of the LIPFM torque gains (robustness to model error).

The LIPFM (paper Eqs. 3-4) is driven by the hip torque through
two gains::

    x_ddot     = omega^2 x - a tau,     a = 1 / (m z0)   [1 / (kg m)]
    theta_ddot = c tau,                 c = 1 / J        [1 / (kg m^2)]

An error of +-20 % in the robot's mass, CoM height or trunk inertia moves
``a`` and ``c`` (in the estimator's coordinates: a CoM-height error also
scales the estimated ``x``), and the tuned LQR, fixed on the nominal gains, is
then linearly unstable for about 6 % of such robots (docs/robustness.md).  A
fixed gain cannot cover the whole range; the gains themselves can be measured.

:class:`TorqueGainIdentifier` fits ``a`` and ``c`` by least squares from the
integrated equations over a window ``W`` while the commanded torque stays
within a band (mean ``tau_bar``)::

    theta_dot(t) - theta_dot(t - W) = c tau_bar W
    x_dot(t) - x_dot(t - W)         = omega^2 int_{t-W}^{t} x dt - a tau_bar W

The torque integral is taken over the commands ``lag`` before the window (the
actuator and sensing delay), and only windows whose command stayed within
``constancy`` for ``settle`` before the window as well are used: then the part
of the unknown lag that ``lag`` misses (SEA, 1-5 ms of sensing) biases the
integral by at most ``constancy`` times that part, a few per cent.
``omega^2`` is fitted with ``a`` (two regressors) so that ``a`` is not biased
by it, but the identified model keeps the nominal ``omega``: it is weakly
excited, and its error matters less than those of ``a`` and ``c``
(docs/robustness.md).  The estimate starts at the nominal model with the
weight of ``prior_samples`` windows of full torque and of a CoM offset
``prior_offset`` (a ridge prior), forgets with time constant ``forget_time``
and is clamped to ``bounds`` times the nominal value; a push (or a saturated
LQR) gives the excitation, at rest nothing changes.

This module is hand-written: it is a scalar recursive least-squares fit,
simpler than any library's general estimator, with the windowing that the
SEA lag requires.

"""

from collections import deque
from dataclasses import dataclass
import math
from typing import Tuple

from hip_reflex import _checks
from hip_reflex.errors import InvalidParameter
from hip_reflex.model.lipfm import LipfmParams

__all__ = ['AdaptationConfig', 'TorqueGainIdentifier']


@dataclass(frozen=True)
class AdaptationConfig:
    """
    Settings of :class:`TorqueGainIdentifier`.

    Attributes
    ----------
    enabled : bool
        Identify and use the identified gains (False: the nominal model).
    window : float
        Regression window ``W`` [s], > 0.
    settle : float
        The command must also have stayed in the band this long before the
        window [s], >= ``lag``: longer than the actuator plus sensing lag.
    lag : float
        Nominal delay from command to effect in the estimate [s], >= 0.
    constancy : float
        Largest spread of the command over ``settle + window`` [N m], > 0.
    min_torque : float
        Smallest ``|tau_bar|`` of a usable window [N m], > 0 (excitation).
    prior_samples : float
        Weight of the nominal model, in windows, > 0.
    prior_offset : float
        CoM offset ``x`` [m] of the prior's windows (weight of ``omega^2``), > 0.
    forget_time : float
        Time constant of the exponential forgetting [s], > 0.
    bounds : tuple of 2 float
        The estimate is clamped to ``[bounds[0], bounds[1]]`` times nominal,
        ``0 < bounds[0] < 1 < bounds[1]``.
    min_change : float
        Relative change of a gain that counts as new (re-designs the LQR) [-],
        >= 0.
    model_tolerance : float
        Largest relative departure of the identified ``a`` or ``c`` from the
        configured model for which primitives are still planned [-], > 0
        (judged on :attr:`TorqueGainIdentifier.significant_departure`).
        Beyond it the time-optimal primitive, which amplifies a model error
        like ``e^{omega T}``, is not trusted: the commander's closed-loop
        reflex hands over to the (re-designed) LQR and plans no primitive until
        the model is updated (the open-loop and Pratt baselines are not gated).
    cold_samples : int
        While the identifier has fitted fewer windows than this in all (a cold
        start: no push seen yet), a push is first answered by the LQR, and the
        closed-loop reflex's primitive is planned from the state then, once
        ``cold_samples`` windows of the push's own response are in or
        ``cold_wait`` has passed; 0: never wait.  The first bangs of the
        primitive and of the saturated LQR push the same way, and the wait
        lets the model gate act before the plan.
    cold_wait : float
        Longest such wait [s], > 0.
    min_excitation : float
        Information the data must hold before the model may be judged off,
        in windows of full torque (``sum r_tau^2 / (tau_max W)^2``) [-], >= 0:
        a few windows of a standing robot's small torques are no evidence.
    significance : float
        Standard errors by which a departure must exceed ``model_tolerance``
        to count [-], >= 0.
    early_tolerance : float
        Largest departure that does not count while the data are short of that
        evidence (fewer than 3 windows, or below ``min_excitation``) [-], > 0:
        the nominal robot's first windows scatter by up to ~7 %, a robot 20 %
        off reads beyond 10 % and fell on a primitive (docs/robustness.md 2.2).
    height_band : float
        Windows are fitted only while the estimated CoM height is within this
        of the robot's standing height [m], > 0: a robot settling or sagging
        (at start-up, after a fall) is not the LIPFM of the gains.
    push_guard : float
        No window is fitted from a detected push until this long after it
        [s], >= 0: a push is an external force that the fit would take for
        a wrong torque gain (a 44 N, 0.1 s shove read as ``a x0.79`` and
        closed the gate on the nominal robot); impulses need none, wrenches
        last up to about 0.1 s.

    """

    enabled: bool = True
    window: float = 0.03  # [s]
    settle: float = 0.015  # [s]
    lag: float = 0.005  # [s]
    constancy: float = 6.0  # [N m]
    min_torque: float = 4.0  # [N m]
    prior_samples: float = 1.0  # [-]
    prior_offset: float = 0.03  # [m]
    forget_time: float = 300.0  # [s]
    bounds: Tuple[float, float] = (0.5, 2.0)
    min_change: float = 0.03  # [-]
    model_tolerance: float = 0.05  # [-]
    cold_samples: int = 4
    cold_wait: float = 0.1  # [s]
    min_excitation: float = 3.0  # [-] windows of full torque
    significance: float = 2.0  # [-] standard errors
    early_tolerance: float = 0.10  # [-]
    height_band: float = 0.02  # [m]
    push_guard: float = 0.12  # [s]

    def __post_init__(self):
        if not isinstance(self.enabled, bool):
            raise InvalidParameter(f'AdaptationConfig.enabled must be a bool, '
                                   f'got {self.enabled!r}')
        for name in ('window', 'constancy', 'min_torque', 'prior_samples', 'prior_offset',
                     'forget_time', 'model_tolerance', 'cold_wait', 'height_band',
                     'early_tolerance'):
            object.__setattr__(self, name, _checks.real(f'AdaptationConfig.{name}',
                                                        getattr(self, name), InvalidParameter,
                                                        positive=True))
        for name in ('settle', 'lag', 'min_change', 'min_excitation', 'significance',
                     'push_guard'):
            object.__setattr__(self, name, _checks.real(f'AdaptationConfig.{name}',
                                                        getattr(self, name), InvalidParameter,
                                                        nonnegative=True))
        count = self.cold_samples
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise InvalidParameter(f'AdaptationConfig.cold_samples must be an int >= 0, '
                                   f'got {count!r}')
        try:
            lo, hi = (float(v) for v in self.bounds)
        except (TypeError, ValueError):
            raise InvalidParameter(f'AdaptationConfig.bounds must be 2 numbers, '
                                   f'got {self.bounds!r}') from None
        if not (0.0 < lo < 1.0 < hi < math.inf):
            raise InvalidParameter(f'AdaptationConfig.bounds must satisfy 0 < lo < 1 < hi, '
                                   f'got {self.bounds!r}')
        object.__setattr__(self, 'bounds', (lo, hi))
        if self.lag > self.settle:
            raise InvalidParameter(f'AdaptationConfig.lag ({self.lag!r}) must not exceed '
                                   f'settle ({self.settle!r})')


class TorqueGainIdentifier:
    """
    Recursive least-squares estimate of the LIPFM's ``a``, ``c`` and ``omega^2``.

    Parameters
    ----------
    nominal : LipfmParams
        The nominal model (prior and ``tau_max``).
    config : AdaptationConfig
        Settings.

    """

    def __init__(self, nominal: LipfmParams, config: AdaptationConfig = AdaptationConfig()):
        if not isinstance(nominal, LipfmParams):
            raise InvalidParameter(f'nominal must be a LipfmParams, got {nominal!r}')
        if not isinstance(config, AdaptationConfig):
            raise InvalidParameter(f'config must be an AdaptationConfig, got {config!r}')
        self._nominal = nominal
        self._cfg = config
        # Nominal (a, c, omega^2) and the prior weights (windows of full torque /
        # of a CoM offset prior_offset: regressor tau_max W, prior_offset W).
        self._p0 = (1.0 / (nominal.mass * nominal.com_height), 1.0 / nominal.inertia,
                    nominal.omega ** 2)
        torque = nominal.tau_max * config.window
        offset = config.prior_offset * config.window
        self._w0 = (config.prior_samples * torque * torque,
                    config.prior_samples * offset * offset)
        self.reset()

    def reset(self):
        """Forget every sample: back to the nominal model."""
        self._history = deque()  # (stamp, x, x_dot, theta_dot, tau) in stamp order
        # Forgetting sums of the normal equations: x channel [[tt, tx], [tx, xx]],
        # right-hand sides ty (torque * dx_dot), xy (int x * dx_dot); pitch ty_c.
        # ... and the sums of squares of the two left-hand sides (residuals).
        self._sums = [0.0] * 8  # tt, tx, xx, ty, xy, ty_c, yy, yy_c
        self._sigma = (math.inf, math.inf)  # standard errors of a, c
        self._last_sample = -math.inf
        self._last_stamp = None
        self._paused_until = -math.inf  # [s] no window before (an external push acts)
        self.samples = 0
        self._sigma = (math.inf, math.inf)
        self._a, self._c, self._w2 = self._p0

    @property
    def torque_gain(self) -> float:
        """Return the estimate of ``a = 1 / (m z0)`` [1/(kg m)]."""
        return self._a

    @property
    def pitch_gain(self) -> float:
        """Return the estimate of ``c = 1 / J`` [1/(kg m^2)]."""
        return self._c

    @property
    def omega_squared(self) -> float:
        """Return the estimate of ``omega^2 = g / z0`` [1/s^2]."""
        return self._w2

    @property
    def ratios(self) -> Tuple[float, float, float]:
        """Return ``(a, c, omega^2)`` over their nominal values."""
        a0, c0, w0 = self._p0
        return self._a / a0, self._c / c0, self._w2 / w0

    @property
    def departure(self) -> float:
        """Return ``max(|a / a_nominal - 1|, |c / c_nominal - 1|)`` [-]."""
        ratio_a, ratio_c, _ = self.ratios
        return max(abs(ratio_a - 1.0), abs(ratio_c - 1.0))

    @property
    def excitation(self) -> float:
        """
        Return the information in the fitted windows, in windows of full torque [-].

        ``sum r_tau^2 / (tau_max W)^2`` over the data (with forgetting, without
        the prior): a push answered at full torque adds about one per window.
        """
        return self._sums[0] / self._w0[0] * self._cfg.prior_samples

    @property
    def significant_departure(self) -> float:
        """
        Return the departure that counts as evidence of a wrong model [-].

        ``max_k (|r_k - 1| - z sigma_k)`` over ``a`` and ``c`` (``r_k`` the
        ratio to the nominal gain, ``sigma_k`` its standard error, ``z`` the
        ``significance``): the model is judged off on a departure that its
        scatter does not explain.  While the data are short of evidence
        (fewer than 3 windows, or :attr:`excitation` below ``min_excitation``)
        it is :attr:`departure` if that exceeds ``early_tolerance`` and 0
        otherwise: a few windows judge only a large error.
        """
        cfg = self._cfg
        if self.samples < 3 or self.excitation < cfg.min_excitation:
            departure = self.departure
            return departure if departure > cfg.early_tolerance else 0.0
        ratio_a, ratio_c, _ = self.ratios
        sigma_a, sigma_c = self._sigma
        return max(0.0, abs(ratio_a - 1.0) - cfg.significance * sigma_a,
                   abs(ratio_c - 1.0) - cfg.significance * sigma_c)

    @property
    def standard_errors(self) -> Tuple[float, float]:
        """
        Return the standard errors of ``a / a_nominal`` and ``c / c_nominal`` [-].

        ``s^2 [M^-1]_kk`` with ``s^2`` the residual variance of the fit (over
        ``samples - 2`` and ``samples - 1`` degrees of freedom) and ``M`` its
        normal matrix with the prior; ``inf`` before three windows.  The
        model gate discounts ``significance`` of them
        (:attr:`significant_departure`).
        """
        return self._sigma

    @property
    def config(self) -> AdaptationConfig:
        """Return the settings."""
        return self._cfg

    def params(self) -> LipfmParams:
        """
        Return the identified LIPFM: nominal ``z0`` (``omega``), ``m = 1 / (a z0)``, ``J = 1 / c``.

        ``omega^2`` is fitted only to keep ``a`` unbiased: it is weakly excited
        (its estimate scatters by ~10 % on the nominal robot) and an error in it
        matters little to the LQR (docs/robustness.md).  With no sample yet this
        is the nominal model itself.
        """
        p = self._nominal
        if self.samples == 0:
            return p
        return LipfmParams(mass=1.0 / (self._a * p.com_height), com_height=p.com_height,
                           inertia=1.0 / self._c, tau_max=p.tau_max, gravity=p.gravity)

    def _window(self, stamp):
        """
        Return ``(start sample, int x dt, int tau dt)`` of the window ending at ``stamp``.

        ``int tau dt`` sums the commands held over ``[t0 - lag, stamp - lag]``
        (each held until the next one's stamp).
        """
        cfg = self._cfg
        hist = self._history
        start = prev = None
        area = 0.0
        for h in hist:
            if h[0] < stamp - cfg.window - 1e-9:
                continue
            if start is None:
                start = h
            else:
                area += 0.5 * (h[1] + prev[1]) * (h[0] - prev[0])
            prev = h
        lo, hi = start[0] - cfg.lag, stamp - cfg.lag
        impulse = 0.0
        for h, nxt in zip(hist, list(hist)[1:] + [None]):
            end = nxt[0] if nxt is not None else stamp
            a, b = max(h[0], lo), min(end, hi)
            if b > a:
                impulse += h[4] * (b - a)
        return start, area, impulse

    def pause(self, stamp: float) -> None:
        """
        Fit no window until ``push_guard`` after a push detected at ``stamp`` [s].

        The history is dropped, so that no later window spans the push either.
        """
        self._paused_until = max(self._paused_until, float(stamp) + self._cfg.push_guard)
        self._history.clear()

    def interrupt(self) -> None:
        """Drop the history: the next window starts after this (a tick that was not fed)."""
        self._history.clear()

    def update(self, stamp: float, state, tau: float) -> bool:
        """
        Add one tick: the estimate at ``stamp`` and the torque commanded then.

        Parameters
        ----------
        stamp : float
            Stamp of the estimate [s]; a stamp not after the last is ignored.
        state : sequence of 4 float
            ``(x, x_dot, theta, theta_dot)`` [m, m/s, rad, rad/s].
        tau : float
            Hip torque commanded for this tick [N m].

        Returns
        -------
        bool
            True if a window was fitted this tick.

        """
        cfg = self._cfg
        x, x_dot, _theta, theta_dot = (float(v) for v in state)
        values = (float(stamp), x, x_dot, theta_dot, float(tau))
        if not all(math.isfinite(v) for v in values):
            return False
        stamp = values[0]
        if self._last_stamp is not None and stamp <= self._last_stamp:
            return False
        self._last_stamp = stamp
        hist = self._history
        if stamp < self._paused_until:
            hist.clear()
            return False
        hist.append(values)
        span = cfg.window + cfg.settle
        while len(hist) > 2 and hist[1][0] <= stamp - span:
            hist.popleft()
        if (not cfg.enabled or stamp - hist[0][0] < span - 1e-9
                or stamp - self._last_sample < 0.5 * cfg.window):
            return False  # too little history, or half-overlapping the last window
        taus = [h[4] for h in hist]
        top, bottom = max(taus), min(taus)
        if top - bottom > cfg.constancy or max(top, -bottom) < cfg.min_torque:
            # Not steady, or |tau| < min_torque throughout (the held-command integral
            # then cannot reach min_torque x width): no window (cheap test first).
            return False
        start, area, impulse = self._window(stamp)
        width = stamp - start[0]
        if width < 0.5 * cfg.window or abs(impulse) < cfg.min_torque * width:
            return False
        self._fit(stamp, -impulse, area, x_dot - start[2], theta_dot - start[3])
        return True

    def _fit(self, stamp, r_tau, r_x, dx_dot, dtheta_dot):
        """
        Add a window and re-solve the ridge least squares.

        ``dx_dot = a r_tau + omega^2 r_x`` and ``dtheta_dot = -c r_tau``
        (``r_tau = -int tau dt``, ``r_x = int x dt``).
        """
        cfg = self._cfg
        sums = self._sums
        if self.samples:
            decay = math.exp(-(stamp - self._last_sample) / cfg.forget_time)
            sums[:] = [v * decay for v in sums]
        for i, v in enumerate((r_tau * r_tau, r_tau * r_x, r_x * r_x, r_tau * dx_dot,
                               r_x * dx_dot, -r_tau * dtheta_dot, dx_dot * dx_dot,
                               dtheta_dot * dtheta_dot)):
            sums[i] += v
        self._last_sample = stamp
        self.samples += 1
        (a0, c0, w0), (wt, wx) = self._p0, self._w0
        tt, tx, xx, ty, xy = sums[0] + wt, sums[1], sums[2] + wx, sums[3] + wt * a0, \
            sums[4] + wx * w0
        det = tt * xx - tx * tx
        a = (ty * xx - tx * xy) / det
        w2 = (tt * xy - tx * ty) / det
        c = (sums[5] + wt * c0) / (sums[0] + wt)
        if self.samples >= 3:
            # Residual sums of squares of the two fits (data part, unclamped estimates).
            ssr_x = (sums[6] - 2.0 * (a * sums[3] + w2 * sums[4]) + a * a * sums[0]
                     + 2.0 * a * w2 * sums[1] + w2 * w2 * sums[2])
            ssr_c = sums[7] - 2.0 * c * sums[5] + c * c * sums[0]
            var_x = max(ssr_x, 0.0) / (self.samples - 2)
            var_c = max(ssr_c, 0.0) / (self.samples - 1)
            self._sigma = (math.sqrt(var_x * xx / det) / a0,
                           math.sqrt(var_c / (sums[0] + wt)) / c0)
        lo, hi = cfg.bounds
        self._a = min(max(a, lo * a0), hi * a0)
        self._c = min(max(c, lo * c0), hi * c0)
        self._w2 = min(max(w2, lo * w0), hi * w0)
