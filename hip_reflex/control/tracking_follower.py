"""
The tracking follower (``controller='closed_loop'``, ``'tracking'``): nominal plus LQR feedback.

The nominal is the exact LIPFM state under the primitive planned at the
push, advanced in closed form; the LQR acts on the deviation from it, with
fresh nominals when the deviation grows and a latched pitch guard.
"""

import math
from typing import Optional

from hip_reflex.control.follower_base import _Follower
from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.model.lipfm import _advance
from hip_reflex.planning.primitives import mean_torque

__all__ = ['TrackingFollower']


class TrackingFollower(_Follower):
    """
    Track the nominal primitive trajectory with LQR feedback on the deviation.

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
        first = self.start_stamp is None
        self.primitive = self._solve_gentle(state) if gentle else self._solve(state)
        self.stages = stage
        self._guarded = False
        self._braking = False
        self.start_stamp = float(now)
        self._nominal = tuple(float(v) for v in state)
        self._nominal_t = 0.0
        self.reason = (f'tracking: sign {self.primitive.sign:+d}, T = {self.primitive.T:.4g} s, '
                       f'a = {self.primitive.a:.3g}, b = {self.primitive.b:.3g}')
        if first:  # the push's own plan (not a re-track or a residual stage)
            self._judge_push(state)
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
        handover = self._handover_reason(state)
        if handover is not None:
            self.reason = handover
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
        tau_ff = mean_torque(self.primitive, t_ff, t_ff + dt)
        k = self._tracking_gain
        tau = self._clip(tau_ff - (k[0] * dev[0] + k[1] * dev[1] + k[2] * dev[2]
                                   + k[3] * dev[3]))
        guarded = self._pitch_guard(state, tau)
        if guarded != tau:
            self._guarded = True
            self._braking = True
        return guarded
