"""
The settings of the closed-loop followers, and the ``controller`` values that pick one.

:data:`CONTROLLERS` lists who follows a push; :class:`ClosedLoopConfig` holds
the re-planning period, the switch advance (the actuator delay), the
hand-over box and its re-entry bound, the residual stages, the tracking
gain and the pitch guard, each checked when the config is made.
"""

from dataclasses import dataclass
import math
from typing import Optional

__all__ = ['CONTROLLERS', 'ClosedLoopConfig']

#: Values of the ``controller`` setting.
CONTROLLERS = ('closed_loop', 'tracking', 'replan', 'open_loop', 'lqr', 'pratt')


@dataclass(frozen=True)
class ClosedLoopConfig:
    """
    Settings of the closed-loop followers.

    Attributes
    ----------
    replan_period : float
        Re-plan every this many seconds [s] (``ReplanningFollower``), > 0.
    switch_advance : float
        Each switching time (and the end) is advanced by this [s], >= 0: the
        effective actuator delay (SEA, docs/simulation.md).
    handover_s, handover_theta, handover_theta_dot : float
        Hand-over box: ``|S|`` [m/s], ``|theta|`` [rad], ``|theta_dot|`` [rad/s].
    handover_time : float
        A plan with less than this left [s] counts as ended.
    reenter_s : float
        After a hand-over, ``|S|`` [m/s] beyond which the commander re-plans
        (hysteresis: well above ``handover_s``).
    remainder_s_tolerance : float
        Largest ``|S(T)|`` [m/s] accepted from a one-segment remainder.
    continue_fresh : bool
        In the last segment, try a fresh primitive of the running sign first.
    max_stages : int
        Primitives per push (the first plus residual stages), >= 1; then the LQR.
    stage_duration : float
        Target duration of a residual stage [s] (its torque level is chosen for it).
    orbit_tail : bool
        After a hand-over the LQR acts on the deviation from the stable orbit.
    tracking_q : tuple of 4 or 5 float, optional
        LQR weights (R = 1) of the tracking feedback; None: the tail LQR's gain.
    pitch_guard : float
        Brake fully when the trunk would stop beyond this pitch [rad]; 0: off.
    retrack_s, retrack_theta : float
        Tracking deviation in ``S`` [m/s] / ``theta`` [rad] that starts a fresh
        nominal (a new stage).
    track_tail : float
        Tracking: after the nominal ends, keep tracking its free decay for up
        to this long [s] (0: start a residual stage instead).
    handover_settle : float
        The hand-over box also needs the LQR to bring the state into
        ``settle_box`` within this time [s] in the model; 0: off (tracking
        only: the re-planning follower hands over by the box alone).
    settle_box : tuple of 3 float
        ``|S|`` [m/s], ``|theta|`` [rad], ``|theta_dot|`` [rad/s]: a settled state
        (inside the recovery test's 0.01, 0.01, 0.05: a margin for noise).
    lqr_handover : bool
        The hand-over rule: a push whose primitive is not shorter than the
        LQR's predicted time into the hand-over box (same model) goes to the
        LQR alone (no orbit tail, no re-entry).

    """

    replan_period: float = 0.005  # [s]
    switch_advance: float = 0.004  # [s]
    handover_s: float = 0.02  # [m/s]
    handover_theta: float = 0.02  # [rad]
    handover_theta_dot: float = 0.1  # [rad/s]
    handover_time: float = 0.02  # [s]
    reenter_s: float = 0.1  # [m/s]
    remainder_s_tolerance: float = 0.03  # [m/s]
    continue_fresh: bool = False
    max_stages: int = 4
    stage_duration: float = 0.38  # [s]
    orbit_tail: bool = True
    tracking_q: Optional[tuple] = None
    pitch_guard: float = 1.3  # [rad]
    retrack_s: float = 0.08  # [m/s]
    retrack_theta: float = 0.15  # [rad]
    track_tail: float = 0.0  # [s]
    handover_settle: float = 0.1  # [s]
    settle_box: tuple = (0.006, 0.006, 0.04)
    lqr_handover: bool = True

    def __post_init__(self):
        flags = ('continue_fresh', 'orbit_tail', 'lqr_handover')
        for name in flags:
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f'ClosedLoopConfig.{name} must be a bool, '
                                 f'got {getattr(self, name)!r}')
        stages = self.max_stages
        if isinstance(stages, bool) or not isinstance(stages, int) or stages < 1:
            raise ValueError(f'ClosedLoopConfig.max_stages must be an int >= 1, got {stages!r}')
        if self.tracking_q is not None:
            q = tuple(self.tracking_q)
            if len(q) not in (4, 5) or not all(isinstance(v, (int, float)) and math.isfinite(v)
                                               and v >= 0.0 for v in q):
                raise ValueError(f'ClosedLoopConfig.tracking_q must be 4 or 5 finite numbers '
                                 f'>= 0, got {self.tracking_q!r}')
            object.__setattr__(self, 'tracking_q', q)
        for name, value in self.__dict__.items():
            if name in flags or name in ('max_stages', 'tracking_q', 'settle_box'):
                continue
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value) or value < 0.0):
                raise ValueError(f'ClosedLoopConfig.{name} must be finite and >= 0, '
                                 f'got {value!r}')
        for name in ('replan_period', 'handover_s', 'reenter_s', 'stage_duration', 'retrack_s',
                     'retrack_theta'):
            if getattr(self, name) <= 0.0:
                raise ValueError(f'ClosedLoopConfig.{name} must be > 0, '
                                 f'got {getattr(self, name)!r}')
        box = self.settle_box
        if not (isinstance(box, tuple) and len(box) == 3
                and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                        and math.isfinite(v) and v > 0.0 for v in box)):
            raise ValueError(f'ClosedLoopConfig.settle_box must be 3 finite bounds > 0, '
                             f'got {box!r}')
        if self.reenter_s <= self.handover_s:
            raise ValueError(f'ClosedLoopConfig.reenter_s ({self.reenter_s!r}) must exceed '
                             f'handover_s ({self.handover_s!r}) for hysteresis')
