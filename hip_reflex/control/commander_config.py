"""
The settings of the Commander: :class:`CommanderConfig`, validated when built.

The LQR gain and the tick period, the sensor timeout, the planner's torque
budget and limits, the knee height-hold gains, the controller that follows a
push and the settings of the closed-loop followers and of the online
identification.  A setting out of range raises ``ValueError`` naming it.
"""

from dataclasses import dataclass
import math
from typing import Optional, Sequence, Tuple

from hip_reflex.control.control_defaults import lqr_gain as design_gain
from hip_reflex.control.payload import PayloadConfig
from hip_reflex.control.replanner import ClosedLoopConfig, CONTROLLERS
from hip_reflex.estimation.adaptation import AdaptationConfig
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.model.virtual_leg import DEFAULT_HEIGHT_GAINS, HeightGains
import numpy as np


@dataclass(frozen=True)
class CommanderConfig:
    """
    Settings of :class:`Commander`.

    Attributes
    ----------
    lqr_gain : sequence of 4 float or (1, 4) array
        ``K`` of ``tau = -K (x, x_dot, theta, theta_dot)`` [N, N s, N m, N m s]
        (e.g. from :func:`hip_reflex.control.lqr.design_lqr`).
    control_period : float
        Nominal tick period [s], > 0: the starting value of the measured
        period (:attr:`Commander.tick_period`) with which a tick's torque is
        averaged over the time it will be held.
    sensor_timeout : float
        Age of the older input stream beyond which the mode is STALE [s], > 0.
    torque_headroom : float
        Fraction (0, 1] of ``tau_max`` the primitive is planned with (the rest
        is headroom); the command is clipped to the full ``tau_max``.
    theta_max : float or None
        Trunk pitch limit for the planner [rad] (None: not checked).
    mu : float or None
        Friction coefficient for the planner (None: not checked).
    unrecoverable_exit_s : float
        ``|S|`` [m/s] below which UNRECOVERABLE hands over to STANDING.
    height_gains : HeightGains
        Knee height-hold gains.
    controller : str
        Who follows a push (:data:`hip_reflex.control.replanner.CONTROLLERS`):
        ``'closed_loop'`` (default) and ``'tracking'`` track the nominal
        primitive with LQR feedback
        (:class:`hip_reflex.control.replanner.TrackingFollower`); ``'replan'``
        re-plans the primitive from the measured state
        (:class:`hip_reflex.control.replanner.ReplanningFollower`); ``'open_loop'`` plays
        the primitive planned at the push (the paper); ``'pratt'`` plays
        Pratt's single bang (Eq. 9) open loop; ``'lqr'`` ignores pushes (the
        saturated LQR alone, the baseline).
    closed_loop : ClosedLoopConfig
        Settings of the closed-loop followers.
    adaptation : AdaptationConfig
        Online identification of the torque gains (:mod:`hip_reflex.estimation.adaptation`);
        off by default here (the nodes and :mod:`hip_reflex.eval.evaluation` turn it on).
    lqr_weights : tuple (q, r) or None
        LQR weights (:func:`hip_reflex.control.control_defaults.lqr_gain`) with which
        ``lqr_gain`` is re-designed for an identified model that is off beyond
        the tolerance; None: the gain is kept (the gate still acts).
    payload : PayloadConfig
        The standing law's online payload estimate, CoM bias and holding
        torque (:mod:`hip_reflex.control.payload`); off by default here (the
        nodes and :mod:`hip_reflex.eval.evaluation` turn it on).

    """

    lqr_gain: Sequence[float]
    control_period: float = 0.001  # [s]
    sensor_timeout: float = 0.05  # [s]
    torque_headroom: float = 1.0  # [-]
    theta_max: Optional[float] = None  # [rad]
    mu: Optional[float] = None  # [-]
    unrecoverable_exit_s: float = 0.01  # [m/s]
    height_gains: HeightGains = DEFAULT_HEIGHT_GAINS
    controller: str = 'closed_loop'
    closed_loop: ClosedLoopConfig = ClosedLoopConfig()
    adaptation: AdaptationConfig = AdaptationConfig(enabled=False)
    lqr_weights: Optional[Tuple[Sequence[float], float]] = None
    payload: PayloadConfig = PayloadConfig()

    def __post_init__(self):
        if self.controller not in CONTROLLERS:
            raise ValueError(f'CommanderConfig.controller must be one of {CONTROLLERS}, '
                             f'got {self.controller!r}')
        if not isinstance(self.closed_loop, ClosedLoopConfig):
            raise ValueError(f'CommanderConfig.closed_loop must be a ClosedLoopConfig, '
                             f'got {self.closed_loop!r}')
        try:  # accepts a 4-sequence or a (1, 4) gain matrix
            gain = tuple(float(k) for k in np.asarray(self.lqr_gain, dtype=float).ravel())
        except (TypeError, ValueError):
            raise ValueError(f'CommanderConfig.lqr_gain must be 4 numbers, '
                             f'got {self.lqr_gain!r}') from None
        if len(gain) != 4 or not all(math.isfinite(k) for k in gain):
            raise ValueError(f'CommanderConfig.lqr_gain must be 4 finite numbers, got {gain!r}')
        object.__setattr__(self, 'lqr_gain', gain)
        for name in ('control_period', 'sensor_timeout', 'torque_headroom',
                     'unrecoverable_exit_s'):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value) or value <= 0.0):
                raise ValueError(f'CommanderConfig.{name} must be finite and > 0, got {value!r}')
        if self.torque_headroom > 1.0:
            raise ValueError(f'CommanderConfig.torque_headroom must be <= 1, '
                             f'got {self.torque_headroom!r}')
        for name in ('theta_max', 'mu'):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, (int, float))
                                      or not math.isfinite(value) or value <= 0.0):
                raise ValueError(f'CommanderConfig.{name} must be None or finite > 0, '
                                 f'got {value!r}')
        if not isinstance(self.adaptation, AdaptationConfig):
            raise ValueError(f'CommanderConfig.adaptation must be an AdaptationConfig, '
                             f'got {self.adaptation!r}')
        if self.lqr_weights is not None:
            try:
                q, r = self.lqr_weights
                design_gain(RobotModel().lipfm_params(), q, r)
            except (TypeError, ValueError) as exc:
                raise ValueError(f'CommanderConfig.lqr_weights must be (q, r) of an LQR '
                                 f'design, got {self.lqr_weights!r}: {exc}') from None
        if not isinstance(self.payload, PayloadConfig):
            raise ValueError(f'CommanderConfig.payload must be a PayloadConfig, '
                             f'got {self.payload!r}')
        if not isinstance(self.height_gains, HeightGains):
            raise ValueError(f'CommanderConfig.height_gains must be HeightGains, '
                             f'got {self.height_gains!r}')
