"""
The registry of followers: which object follows a push, by controller name.

:data:`FOLLOWERS` maps each controller of
:data:`hip_reflex.control.replanner.CONTROLLERS` to a :class:`FollowerKind`:
whether its follower is closed loop and the factory that builds one for a
push.  Every follower offers what the Commander ticks:

``begin(stamp, initial, event) -> (primitive or None, reason)``
    Plan from the LIPFM state ``initial`` at ``stamp``; ``event`` is the push
    (None: a closed-loop re-entry).  None: no admissible primitive.
``torque(now, s, dt) -> tau or None``
    The torque [N m] of the tick ``[now, now + dt)`` for the measured state
    4-tuple ``s``; None once it hands over to the LQR.
``primitive``, ``start_stamp``, ``reason``
    The primitive followed, its start stamp [s] and why (for the command).
``closed_loop``
    True for the closed-loop followers (:mod:`hip_reflex.control.replanner`):
    they wait for the identification at a cold start, yield to the LQR when
    the model is off, and their hand-over leads to the orbit tail and the
    re-entry rule.  The open-loop and Pratt baselines
    (:mod:`hip_reflex.control.open_loop`) play their primitive as in the paper.
"""

from dataclasses import dataclass
from typing import Callable, Optional

from hip_reflex.control.open_loop import OpenLoopFollower
from hip_reflex.control.replanner import ReplanningFollower, TrackingFollower
from hip_reflex.errors import UnrecoverableDisturbance


def push_label(event) -> str:
    """Return how the Commander's reasons name a push: ``'push (case c, S0 = s m/s)'``."""
    return f'push (case {event.case}, S0 = {event.s0:.4g} m/s)'


class _ClosedLoopBegin:
    """``begin`` of the closed-loop followers (mixed into the replanner's classes)."""

    closed_loop = True

    def begin(self, stamp, initial, event):
        """Plan from ``initial`` at ``stamp``; return ``(primitive or None, reason)``."""
        what = 'left the LQR region, re-plan' if event is None else push_label(event)
        try:
            primitive = self.start(stamp, initial.as_tuple())
        except (UnrecoverableDisturbance, ValueError) as exc:  # or malformed input
            return None, f'no admissible primitive: {exc}; step required'
        return primitive, f'{what}: {self.reason}'


class ClosedLoopTracking(_ClosedLoopBegin, TrackingFollower):
    """:class:`~hip_reflex.control.replanner.TrackingFollower` as the Commander ticks it."""


class ClosedLoopReplanning(_ClosedLoopBegin, ReplanningFollower):
    """:class:`~hip_reflex.control.replanner.ReplanningFollower` as the Commander ticks it."""


@dataclass(frozen=True)
class FollowerKind:
    """
    How one controller follows a push.

    Attributes
    ----------
    closed_loop : bool
        Its follower is closed loop (see the module docstring).
    make : callable or None
        ``make(params, plan_params, gain, config, lqr) -> follower`` with the
        LIPFM of the feedback, the LIPFM of the plan (torque budget), the LQR
        gain, the :class:`~hip_reflex.control.commander_config.CommanderConfig`
        and ``lqr(s) -> tau``; None: pushes are not followed (the LQR alone).

    """

    closed_loop: bool
    make: Optional[Callable]


def _closed(cls):
    def make(params, plan_params, gain, config, lqr):
        return cls(params, plan_params, gain, config.closed_loop,
                   theta_max=config.theta_max, mu=config.mu)
    return make


def _open(kind):
    def make(params, plan_params, gain, config, lqr):
        return OpenLoopFollower(plan_params, kind, config.theta_max, config.mu, lqr)
    return make


#: Controller name -> :class:`FollowerKind`; one entry per controller of ``CONTROLLERS``.
FOLLOWERS = {
    'closed_loop': FollowerKind(closed_loop=True, make=_closed(ClosedLoopTracking)),
    'tracking': FollowerKind(closed_loop=True, make=_closed(ClosedLoopTracking)),
    'replan': FollowerKind(closed_loop=True, make=_closed(ClosedLoopReplanning)),
    'open_loop': FollowerKind(closed_loop=False, make=_open('auto')),
    'pratt': FollowerKind(closed_loop=False, make=_open('PRATT')),
    'lqr': FollowerKind(closed_loop=False, make=None),
}
