"""
The paper's open-loop follower: a primitive planned at the push, played by the clock.

:class:`OpenLoopFollower` plans once from the event's frozen state
(:func:`hip_reflex.planning.solver.solve_primitive`; ``kind='PRATT'``: Pratt's
single bang) and follows it from the event's stamp.  Each tick commands the
*average* primitive torque over the tick ``[t, t + dt)``
(:func:`hip_reflex.planning.primitives.mean_torque`), so the commanded
impulse matches the plan
whatever the tick phase; in the tick where the primitive ends (``t <= T < t +
dt``) the rest of the tick gets the LQR torque, and from the next tick on the
LQR commands: the hand-over happens within one tick.
"""

from typing import Callable, Optional, Tuple

from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.model.lipfm import LipfmParams, LipfmState
from hip_reflex.planning.primitives import mean_torque
from hip_reflex.planning.solver import solve_primitive


class OpenLoopFollower:
    """
    Play one primitive open loop, then hand over to the LQR at its end.

    Parameters
    ----------
    plan_params : LipfmParams
        The LIPFM the primitive is planned with (torque budget included).
    kind : str
        Primitive kind for the planner: ``'auto'`` (the paper's choice) or ``'PRATT'``.
    theta_max, mu : float or None
        Trunk pitch limit [rad] and friction coefficient for the planner (None: not checked).
    lqr : callable
        ``lqr(s) -> tau`` [N m], the saturated LQR torque of a state 4-tuple:
        the rest of the tick in which the primitive ends.

    """

    #: Plays its plan as planned: no cold-start wait, no model gate, no orbit tail.
    closed_loop = False

    def __init__(self, plan_params: LipfmParams, kind: str, theta_max: Optional[float],
                 mu: Optional[float], lqr: Callable[[Tuple[float, ...]], float]):
        self._plan_params = plan_params
        self._kind = kind
        self._theta_max = theta_max
        self._mu = mu
        self._lqr = lqr
        self.primitive = None
        self.start_stamp = None
        self.reason = ''

    def begin(self, stamp: float, initial: LipfmState, event):
        """
        Plan from the push ``event`` (its frozen state ``initial``) at ``stamp``.

        Returns
        -------
        tuple (primitive or None, str)
            The primitive and why it runs; None and why no primitive was found
            (the Commander then goes UNRECOVERABLE).

        """
        try:
            primitive = solve_primitive(initial, self._plan_params, self._kind,
                                        theta_max=self._theta_max, mu=self._mu)
        except UnrecoverableDisturbance as exc:
            return None, f'no admissible primitive ({exc.reason}): {exc}; step required'
        except ValueError as exc:  # malformed plan inputs: never leave the robot uncommanded
            return None, f'planning failed: {exc}; step required'
        self.primitive = primitive
        self.start_stamp = stamp
        self.reason = (f'{primitive.kind} primitive (case {event.case}, S0 = {event.s0:.4g} '
                       f'm/s, T = {primitive.T:.4g} s, a = {primitive.a:.4g}, '
                       f'b = {primitive.b:.4g})')
        return primitive, self.reason

    def torque(self, now: float, state, dt: float) -> Optional[float]:
        """
        Return the mean torque [N m] over the tick ``[now, now + dt)``, or None once ended.

        ``state`` is the measured 4-tuple (only the LQR part of the last tick reads it).
        """
        primitive = self.primitive
        t0 = now - self.start_stamp
        if t0 < 0.0:
            t0 = 0.0
        t_end = primitive.T
        if t0 >= t_end:
            self.reason = f'{primitive.kind} primitive ended: LQR'
            return None
        if t0 + dt <= t_end:
            return mean_torque(primitive, t0, t0 + dt)
        # Ends inside this tick: the rest of the tick is the LQR's.
        part = (t_end - t0) / dt
        return part * mean_torque(primitive, t0, t_end) + (1.0 - part) * self._lqr(state)
