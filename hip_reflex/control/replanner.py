"""
Closed-loop primitives (issue 6 items 2-4): re-planning and tracking, ROS-free.

The paper's primitives are open loop; on the simulated biped the LIPFM
mismatch (leg masses, rolling foot, SEA lag) grows like ``e^{omega t}`` and
the open-loop STB falls on the paper's push (DESIGN.md 5.1).  Two closed-loop
followers of a primitive, both ticked at the control rate by
:class:`hip_reflex.control.commander.Commander`:

:class:`ReplanningFollower` (``controller='closed_loop'``)
    Plans with the torque budget ``kappa tau_max`` (headroom) and re-solves
    from the measured state every ``replan_period`` and right after each
    switching time.  While the running plan is in its first segment the
    re-plan is a fresh three-segment primitive
    (:func:`hip_reflex.planning.solver.solve_primitive`); past ``aT`` it is the
    two-segment remainder and past ``bT`` the one-segment remainder, solved
    directly with the torque level free (:mod:`hip_reflex.planning.remainder`), which
    keeps the plan continuous at the feasibility boundaries ``a ~ 0``,
    ``b ~ 1``.
:class:`TrackingFollower` (``controller='tracking'``)
    Tracks the nominal LIPFM trajectory of the primitive planned at the push
    (closed form, :func:`hip_reflex.model.lipfm.propagate`) with the LQR on the
    deviation, ``tau = tau_nom(t) - K (s - s_nom(t))``: the LIPFM is linear,
    so the deviation obeys the same dynamics and the LQR stabilises it within
    the headroom ``(1 - kappa) tau_max``.

Both advance every switching time by ``switch_advance`` (the effective SEA
delay, docs/simulation.md: ~5 ms), respect the pitch limit and friction in the
plan, and hand over to the LQR by a state rule: inside the *hand-over box*
(``|S|``, ``|theta|``, ``|theta_dot|`` small and the LQR unsaturated) or at
the plan's end.  After a hand-over the commander re-plans only on a new push
or if ``|S|`` leaves the larger *re-entry* bound (hysteresis).

"""

from dataclasses import dataclass
import math
from typing import Optional

from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.model.lipfm import _advance, LipfmParams
from hip_reflex.planning.remainder import (solve_final_two_level, solve_one_segment,
                                           solve_two_segments)
from hip_reflex.planning.solver import solve_primitive

__all__ = ['CONTROLLERS', 'ClosedLoopConfig', 'ReplanningFollower', 'TrackingFollower',
           'orbit_deviation', 'orbit_reference', 'primitive_mean']

#: Torque levels (fractions of tau_max) tried for the residual stages.
_GENTLE_LEVELS = (0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.85, 1.0)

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

    def __post_init__(self):
        flags = ('continue_fresh', 'orbit_tail')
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
            if name in flags or name in ('max_stages', 'tracking_q'):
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
        if self.reenter_s <= self.handover_s:
            raise ValueError(f'ClosedLoopConfig.reenter_s ({self.reenter_s!r}) must exceed '
                             f'handover_s ({self.handover_s!r}) for hysteresis')


def orbit_reference(state, omega, elapsed=0.0):
    """
    Return the stable-orbit part of ``state`` after ``elapsed`` seconds of free decay.

    With ``S = omega x + x_dot`` and ``D = omega x - x_dot`` (paper Eq. 6),
    the part with ``S = 0`` is ``x_ref = D / (2 omega)``, ``x_dot_ref =
    -omega x_ref``; unforced, it decays like ``e^{-omega t}`` to the upright
    rest.  Returns ``(x_ref, x_dot_ref, 0, 0)`` at ``elapsed``.
    """
    x_ref = (omega * state[0] - state[1]) / (2.0 * omega) * math.exp(-omega * elapsed)
    return x_ref, -omega * x_ref, 0.0, 0.0


def orbit_deviation(state, omega):
    """Return ``state`` minus its stable-orbit part (:func:`orbit_reference`)."""
    ref = orbit_reference(state, omega)
    return state[0] - ref[0], state[1] - ref[1], state[2], state[3]


def primitive_mean(primitive, t0, t1):
    """
    Mean torque [N m] of a primitive over ``[t0, t1]`` (zero outside ``[0, T)``).

    Exact for the piecewise-constant profile; ``t1 <= t0`` gives the torque at ``t0``.
    """
    if not t1 > t0:
        return float(primitive.torque(t0))
    total = 0.0
    start = 0.0
    for duration, tau in primitive.segments():
        end = start + duration
        lo = start if start > t0 else t0
        hi = end if end < t1 else t1
        if hi > lo:
            total += tau * (hi - lo)
        start = end
    return total / (t1 - t0)


class _Follower:
    """Common part: plan parameters, limits, gain, hand-over box."""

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
        (DESIGN.md 4.4: the pitch limit, not ``|S0| < Phi``, bounds recovery).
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

        ``|S|``, ``|theta|``, ``|theta_dot|`` below the box and the tail LQR
        (on the deviation from the stable orbit, :func:`orbit_deviation`)
        within the budget.
        """
        cfg = self._cfg
        offset = self._params.omega * s[0] + s[1]
        return (abs(offset) < cfg.handover_s and abs(s[2]) < cfg.handover_theta
                and abs(s[3]) < cfg.handover_theta_dot
                and abs(self._lqr(orbit_deviation(s, self._params.omega)))
                < self._plan_params.tau_max)


class ReplanningFollower(_Follower):
    """
    Re-plan the primitive from the measured state (issue 6 item 2).

    Parameters
    ----------
    params : LipfmParams
        Model (full ``tau_max``: the actuator limit the remainders may use).
    plan_params : LipfmParams
        The same with ``tau_max = kappa tau_max`` (the budget of fresh plans).
    gain : sequence of 4 float
        LQR gain (for the hand-over test).
    config : ClosedLoopConfig
        Settings.
    theta_max, mu : float or None
        Pitch limit [rad] and friction coefficient for the planner.

    """

    _name = 'closed loop'

    def start(self, now, state, stage=1, gentle=False):
        """
        Plan from ``state`` (a 4-tuple) at ``now``; ``stage`` counts the primitives.

        ``gentle``: the smallest torque level whose primitive lasts at most
        ``stage_duration`` (:meth:`_solve_gentle`), for the residual stages.

        Raises
        ------
        UnrecoverableDisturbance
            If no primitive exists (the commander then goes UNRECOVERABLE).

        """
        self.primitive = self._solve_gentle(state) if gentle else self._solve(state)
        self.start_stamp = float(now)
        self._last_plan = float(now)
        self._phase = self._phase_at(0.0)
        self.stages = stage
        if stage == 1:
            self.replans = 0
        self.reason = self._describe('planned')
        return self.primitive

    def _describe(self, what):
        p = self.primitive
        return (f'closed-loop {what}: sign {p.sign:+d}, T = {p.T:.4g} s, a = {p.a:.3g}, '
                f'b = {p.b:.3g}, u = {p.tau_max:.3g} N m (re-plans: {self.replans})')

    def _phase_at(self, t):
        """Remaining segments (3, 2, 1, 0) of the running plan at its time ``t``."""
        t_a, t_b, t_end = self.primitive.switch_times()
        if t >= t_end:
            return 0
        if t >= t_b:
            return 1
        if t >= t_a:
            return 2
        return 3

    def _replan(self, now, state, phase):
        p = self.primitive
        sign = p.sign
        params = self._params
        new = None
        try:
            if phase == 3:
                new = self._solve(state, best_effort=False, prefer=p.tau_max)
            elif phase == 2:
                new = solve_two_segments(state, params, sign, p.tau_max,
                                         self._tau_limit, theta_max=self._theta_max)
            elif phase == 1:
                new = None if not self._cfg.continue_fresh else self._continuing(state, sign)
                if new is None:
                    try:
                        remaining = p.T - (now - self.start_stamp + self._cfg.switch_advance)
                        new = solve_final_two_level(state, params, sign, max(remaining, 0.02),
                                                    self._tau_limit)
                    except UnrecoverableDisturbance:
                        new = None
                if new is None:
                    new = solve_one_segment(state, params, sign, self._tau_limit,
                                            s_tolerance=self._cfg.remainder_s_tolerance)
        except UnrecoverableDisturbance:
            new = None
        if new is None and phase == 2:
            try:  # the remainder cannot end on the orbit: a fresh plan within the limits
                new = self._solve(state, best_effort=False)
            except UnrecoverableDisturbance:
                new = None
        if new is None:  # keep following the running plan (admissible when made)
            self._last_plan = float(now)
            return False
        self.primitive = new
        self.start_stamp = float(now)
        self._last_plan = float(now)
        self._phase = self._phase_at(0.0)
        self.replans += 1
        self.reason = self._describe('re-planned')
        return True

    def _continuing(self, state, sign):
        """
        Fresh three-segment plan that continues the running torque (same sign), or None.

        In the last segment the one-segment remainder can meet the posture but
        not ``S``; a fresh primitive whose first segment has the running
        torque's sign meets all three without a torque reversal now.
        """
        try:
            fresh = self._solve(state, best_effort=False)
        except UnrecoverableDisturbance:
            return None
        return fresh if fresh.sign == sign and fresh.a > 0.0 else None

    def torque(self, now, state, dt) -> Optional[float]:
        """
        Torque [N m] for the tick ``[now, now + dt)``, or None to hand over to the LQR.

        ``state`` is ``(x, x_dot, theta, theta_dot)`` measured at ``now``.
        """
        cfg = self._cfg
        if self.in_handover_box(state):
            self.reason = 'closed loop: inside the hand-over box, LQR'
            return None
        t = now - self.start_stamp + cfg.switch_advance
        phase = self._phase_at(t)
        if phase == 0 or t >= self.primitive.T - cfg.handover_time:
            # The plan ends outside the box: a new (small) primitive from here,
            # up to max_stages in all; then the LQR.
            if not self._next_stage(now, state):
                return None
        elif phase != self._phase or now - self._last_plan >= cfg.replan_period - 1e-9:
            if not self._replan(now, state, phase):
                self._phase = phase
        t = now - self.start_stamp + cfg.switch_advance
        return self._pitch_guard(state, self._clip(primitive_mean(self.primitive, t, t + dt)))


class TrackingFollower(_Follower):
    """
    Track the nominal primitive trajectory with LQR feedback on the deviation (item 3).

    ``tau = tau_nom(t + delta) - K (s - s_nom(t))``, clipped to ``tau_max``;
    ``s_nom`` is the exact LIPFM state under the primitive planned at the push
    with the budget ``kappa tau_max`` (advanced tick by tick in closed form).
    """

    _name = 'tracking'

    def __init__(self, params, plan_params, gain, config, theta_max=None, mu=None):
        super().__init__(params, plan_params, gain, config, theta_max=theta_max, mu=mu)
        if config.tracking_q is None:
            self._tracking_gain = self._gain
        else:
            from hip_reflex.control.control_defaults import lqr_gain
            self._tracking_gain = lqr_gain(params, config.tracking_q, 1.0)

    def start(self, now, state, stage=1, gentle=False):
        """Plan the nominal from ``state`` at ``now`` (raises UnrecoverableDisturbance)."""
        self.primitive = self._solve_gentle(state) if gentle else self._solve(state)
        self.stages = stage
        self._guarded = False
        self._braking = False
        self.start_stamp = float(now)
        self._nominal = tuple(float(v) for v in state)
        self._nominal_t = 0.0
        self.reason = (f'tracking: sign {self.primitive.sign:+d}, T = {self.primitive.T:.4g} s, '
                       f'a = {self.primitive.a:.3g}, b = {self.primitive.b:.3g}')
        return self.primitive

    def _nominal_at(self, t):
        """Nominal state at primitive time ``t`` (advanced from the last query)."""
        if t < self._nominal_t:
            t = self._nominal_t
        start = 0.0
        s = self._nominal
        t0 = self._nominal_t
        for duration, tau in list(self.primitive.segments()) + [(math.inf, 0.0)]:
            end = start + duration
            if t0 < end and t > t0:
                hi = min(t, end)
                s = _advance(s, self._params, tau, hi - t0)
                t0 = hi
            start = end
            if t0 >= t:
                break
        self._nominal, self._nominal_t = s, t
        return s

    def torque(self, now, state, dt) -> Optional[float]:
        """Torque [N m] for ``[now, now + dt)``, or None to hand over to the LQR."""
        cfg = self._cfg
        if self.in_handover_box(state):
            self.reason = 'tracking: inside the hand-over box, LQR'
            return None
        if self._braking:
            # Latched pitch guard (hysteresis): brake fully until the trunk stops
            # moving away from upright, then re-track once from there, instead of
            # re-tracking every tick and switching between the nominal and the brake.
            if state[2] * state[3] > 0.0:
                self.reason = 'tracking: pitch guard, braking until the trunk stops'
                return -math.copysign(self._tau_limit, state[3])
            self._braking = False
        t = now - self.start_stamp
        ended = t + cfg.switch_advance >= self.primitive.T - cfg.handover_time
        if ended and cfg.track_tail > 0.0:
            # Keep tracking the nominal's free decay on the stable orbit.
            if t > self.primitive.T + cfg.track_tail:
                self.reason = 'tracking: tail time out, LQR'
                return None
        elif ended:
            if not self._next_stage(now, state):
                return None
            t = 0.0
        nominal = self._nominal_at(max(t, 0.0))
        dev = tuple(a - b for a, b in zip(state, nominal))
        w = self._params.omega
        if self._guarded or (abs(w * dev[0] + dev[1]) > cfg.retrack_s
                             or abs(dev[2]) > cfg.retrack_theta):
            # Far off the nominal (pitch guard, a push the detector did not
            # flag, model error): a fresh full nominal from here (the same
            # stage; best effort if no plan is within the limits).
            try:
                self.start(now, state, stage=self.stages)
            except UnrecoverableDisturbance:
                self.reason = 'tracking: no fresh nominal, LQR'
                return None
            self.replans += 1
            t = 0.0
            dev = (0.0, 0.0, 0.0, 0.0)
        t_ff = t + cfg.switch_advance
        tau_ff = primitive_mean(self.primitive, t_ff, t_ff + dt)
        k = self._tracking_gain
        tau = self._clip(tau_ff - (k[0] * dev[0] + k[1] * dev[1] + k[2] * dev[2]
                                   + k[3] * dev[3]))
        guarded = self._pitch_guard(state, tau)
        if guarded != tau:
            self._guarded = True
            self._braking = True
        return guarded
