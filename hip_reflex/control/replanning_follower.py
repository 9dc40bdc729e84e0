"""
The re-planning follower (``controller='replan'``): re-solve from the measured state.

A fresh three-segment primitive in the first segment, the two- and
one-segment remainders (:mod:`hip_reflex.planning.remainder`) past the
switching times, every ``replan_period`` and right after each switch.
"""

from typing import Optional

from hip_reflex.control.follower_base import _Follower
from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.planning.primitives import mean_torque
from hip_reflex.planning.remainder import (solve_final_two_level, solve_one_segment,
                                           solve_two_segments)

__all__ = ['ReplanningFollower']


class ReplanningFollower(_Follower):
    """
    Re-plan the primitive from the measured state.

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
    # Re-solving ever smaller remainders inside the box chattered (189 torque
    # steps, no recovery on the SEA plant): the box alone ends its plan.
    _settled_handover = False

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
        first = self.start_stamp is None
        self.primitive = self._solve_gentle(state) if gentle else self._solve(state)
        self.start_stamp = float(now)
        self._last_plan = float(now)
        self._phase = self._phase_at(0.0)
        self.stages = stage
        if stage == 1:
            self.replans = 0
        self.reason = self._describe('planned')
        if first:  # the push's own plan (not a re-track or a residual stage)
            self._judge_push(state)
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
        handover = self._handover_reason(state)
        if handover is not None:
            self.reason = handover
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
        return self._pitch_guard(state, self._clip(mean_torque(self.primitive, t, t + dt)))
