"""
What the two closed-loop followers share.

``_Follower``, their base (the feed-forward of a tick is the primitive's
exact mean torque, :func:`hip_reflex.planning.primitives.mean_torque`): the
torque budgets from ``kappa tau_max`` to
``tau_max``, fresh and gentle (residual-stage) plans within the pitch and
friction limits, the stage count, the LQR, the pitch guard, the torque clip
and the hand-over: the box, and the rule that a push whose primitive would
not be shorter than the LQR's predicted settling time is the LQR's
(:func:`hip_reflex.control.lqr_settling.lqr_settling_time`).
"""

import math

from hip_reflex.control.lqr_settling import lqr_settling_time
from hip_reflex.control.orbit import orbit_deviation
from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.model.lipfm import LipfmParams
from hip_reflex.planning.solver import solve_primitive

__all__ = []

#: Torque levels (fractions of tau_max) tried for the residual stages.
_GENTLE_LEVELS = (0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.85, 1.0)


class _Follower:
    """Common part: plan parameters, limits, gain, hand-over box."""

    #: Whether the hand-over box also asks the LQR to settle soon (``handover_settle``).
    _settled_handover = True

    def __init__(self, params: LipfmParams, plan_params: LipfmParams, gain, config,
                 theta_max=None, mu=None):
        self._params = params
        self._plan_params = plan_params
        self._gain = tuple(gain)
        self._cfg = config
        self._theta_max = theta_max
        self._mu = mu
        self._tau_limit = float(params.tau_max)
        # Budgets from kappa tau_max up to tau_max: the most headroom the limits allow.
        kappa = plan_params.tau_max / params.tau_max
        self._budgets = [LipfmParams(mass=params.mass, com_height=params.com_height,
                                     inertia=params.inertia, gravity=params.gravity,
                                     tau_max=params.tau_max * (kappa + (1.0 - kappa) * i / 3.0))
                         for i in range(4)] if kappa < 1.0 else [params]
        self.primitive = None
        self.start_stamp = None
        self.replans = 0
        self.stages = 0
        self.reason = ''
        self.lqr_faster = False  #: the push is handed to the LQR (the hand-over rule)
        self.lqr_time = math.inf  #: the LQR's predicted settling time [s] of the push

    def _judge_push(self, state):
        """
        Apply the hand-over rule to the push's first primitive, planned from ``state``.

        The LQR takes the push when, in the model, it brings ``state`` into the
        hand-over box for good no later than the primitive's duration ``T``
        (:func:`lqr_settling_time` with the LQR saturated at ``tau_max``):
        then following the primitive cannot be faster.  Off when
        ``lqr_handover`` is False.
        """
        self.lqr_faster = False
        self.lqr_time = math.inf
        if not self._cfg.lqr_handover:
            return
        cfg = self._cfg
        self.lqr_time = lqr_settling_time(
            state, self._params, self._gain,
            (cfg.handover_s, cfg.handover_theta, cfg.handover_theta_dot),
            deadline=self.primitive.T)
        self.lqr_faster = self.lqr_time <= self.primitive.T

    def _handover_reason(self, s):
        """Return why the follower hands over to the LQR at state ``s`` now, or None."""
        if self.lqr_faster:
            return (f'{self._name}: the LQR settles sooner (model: {self.lqr_time:.3g} s, '
                    f'primitive T = {self.primitive.T:.3g} s), LQR')
        if self.in_handover_box(s):
            return f'{self._name}: inside the hand-over box, LQR'
        return None

    def _solve(self, state, best_effort=True, prefer=None):
        """
        Fresh three-segment plan: budget ``kappa tau_max`` within the limits if possible.

        Budgets from ``kappa tau_max`` to ``tau_max`` (four steps; ``prefer``
        [N m], the running plan's level, first) within the limits; with
        ``best_effort``, then ``tau_max`` without the limits (the smallest
        pitch excursion of the family; the limits are checked on the model,
        the closed loop may still stay within the fall limit).
        """
        limited = self._theta_max is not None or self._mu is not None
        budgets = list(self._budgets)
        if prefer is not None:  # the running plan's level first: no drift between levels
            params = self._params
            budgets.insert(0, LipfmParams(mass=params.mass, com_height=params.com_height,
                                          inertia=params.inertia, gravity=params.gravity,
                                          tau_max=prefer))
        attempts = [(params, True) for params in budgets]
        if limited and best_effort:
            attempts.append((self._params, False))
        error = None
        for params, with_limits in attempts:
            try:
                return solve_primitive(state, params, 'UTB',
                                       theta_max=self._theta_max if with_limits else None,
                                       mu=self._mu if with_limits else None)
            except UnrecoverableDisturbance as exc:
                error = exc
        raise error

    def _solve_gentle(self, state):
        """
        Residual plan: the smallest torque level whose primitive lasts <= ``stage_duration``.

        A full-torque bang-bang-bang for a small residual lasts a few tens of
        milliseconds, where the actuator lag and the sampling dominate; a
        lower level stretches it to ``stage_duration`` (levels 5 % ... kappa
        of tau_max), within the limits.  Falls back to :meth:`_solve`.
        """
        params = self._params
        longest = None
        for fraction in _GENTLE_LEVELS:
            level = fraction * params.tau_max
            if level > self._plan_params.tau_max:
                break
            budget = LipfmParams(mass=params.mass, com_height=params.com_height,
                                 inertia=params.inertia, gravity=params.gravity, tau_max=level)
            try:
                prim = solve_primitive(state, budget, 'UTB', theta_max=self._theta_max,
                                       mu=self._mu)
            except UnrecoverableDisturbance:
                continue
            if prim.T <= self._cfg.stage_duration:
                return prim
            longest = prim
        return longest if longest is not None else self._solve(state)

    def _next_stage(self, now, state):
        """
        Start a new primitive from ``state`` after the running one ended; False: hand over.

        Up to ``max_stages`` primitives in all: a residual that the LQR would
        remove only slowly (it restores the pitch through the CoM, in about a
        second) is removed by a short primitive (its ``T`` shrinks with the
        residual); the hand-over box ends the sequence.
        """
        if self.stages >= self._cfg.max_stages:
            self.reason = f'{self._name}: {self.stages} stages done, LQR'
            return False
        try:
            self.start(now, state, stage=self.stages + 1, gentle=True)
        except UnrecoverableDisturbance:
            self.reason = f'{self._name}: no further primitive, LQR'
            return False
        return True

    def _lqr(self, s):
        k = self._gain
        return -(k[0] * s[0] + k[1] * s[1] + k[2] * s[2] + k[3] * s[3])

    def _pitch_guard(self, s, tau):
        """
        Override ``tau`` with full braking when the trunk would pass the pitch guard.

        If the trunk moves away from upright (``theta theta_dot > 0``) and even
        full braking from now on, after the actuator delay, stops it beyond
        ``pitch_guard`` (``|theta| + |theta_dot| delta + theta_dot^2 / (2
        0.95 sigma)``, 5 % margin on ``sigma = tau_max / J``), brake fully
        (:mod:`hip_reflex.planning.limits`: the pitch limit, not ``|S0| < Phi``, bounds recovery).
        """
        guard = self._cfg.pitch_guard
        theta, rate = s[2], s[3]
        if guard <= 0.0 or theta * rate <= 0.0:
            return tau
        sigma = 0.95 * self._tau_limit / self._params.inertia
        stop = abs(theta) + abs(rate) * self._cfg.switch_advance + rate * rate / (2.0 * sigma)
        if stop < guard:
            return tau
        self.reason = f'{self._name}: pitch guard (stop at {stop:.3g} rad)'
        return -math.copysign(self._tau_limit, rate)

    def _clip(self, tau):
        limit = self._tau_limit
        return -limit if tau < -limit else (limit if tau > limit else tau)

    def in_handover_box(self, s):
        """
        Return whether ``s = (x, x_dot, theta, theta_dot)`` is inside the hand-over box.

        ``|S|``, ``|theta|``, ``|theta_dot|`` below the box, the tail LQR
        (on the deviation from the stable orbit, :func:`orbit_deviation`)
        within the budget and, with ``handover_settle > 0``, the LQR predicted
        (in the model, :func:`lqr_settling_time`) to bring ``s`` into
        ``settle_box`` within ``handover_settle`` and keep it there for 0.5 s.
        """
        cfg = self._cfg
        offset = self._params.omega * s[0] + s[1]
        if not (abs(offset) < cfg.handover_s and abs(s[2]) < cfg.handover_theta
                and abs(s[3]) < cfg.handover_theta_dot
                and abs(self._lqr(orbit_deviation(s, self._params.omega)))
                < self._plan_params.tau_max):
            return False
        if cfg.handover_settle <= 0.0 or not self._settled_handover:
            return True
        # The LQR must also finish soon: it restores a pitch or CoM residual
        # through the trunk, which costs it most of a second from some states
        # inside the box (docs/control.md).
        return lqr_settling_time(s, self._params, self._gain, cfg.settle_box, step=0.002,
                                 horizon=cfg.handover_settle + 0.5,
                                 deadline=cfg.handover_settle) <= cfg.handover_settle
