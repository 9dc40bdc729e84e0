"""
The Commander's staleness policy: which estimate may be fed back, and what to hold.

An estimate is usable when all its values are finite and its older input
stream is at most ``sensor_timeout`` old; otherwise the Commander is STALE and
sends the safe command (zero hip torque, the knees' gravity feed-forward) on
the last good estimate, or on the nominal standing pose if there never was one.

Why: without fresh data no feedback is trustworthy, and a hip torque computed
from old data can inject energy in the wrong direction; zero hip torque
cannot.  The knees are not zeroed because the robot would fold onto its knees
at once (the standing knee torque is about 16 N m each), while the unforced
LIPFM diverges only with ``e^{omega t}`` (``1/omega`` = 0.2 s), so a short
dropout is survivable and the LQR resumes from the fresh state (any primitive
in progress is dropped: its timing is meaningless by then).
"""

import math
from typing import Optional

from hip_reflex.control.efforts import nominal_state
from hip_reflex.estimation.estimator import EstimatedState


def finite_state(state: EstimatedState) -> bool:
    """Return whether every value of ``state`` is finite."""
    # One isfinite of the sum (a NaN or an infinity anywhere makes it non-finite;
    # only values near 1e308 could overflow it, and those are no state either):
    # the per-value generator cost 5 us a tick.
    return math.isfinite(
        state.stamp + state.x + state.x_dot + state.theta + state.theta_dot + state.z
        + state.z_dot + state.q_hip + state.q_knee + state.joint_stamp + state.imu_stamp)


class SensorGuard:
    """
    Judge each tick's estimate fresh or stale; remember the last good one.

    Parameters
    ----------
    model : hip_reflex.model.robot_model.RobotModel
        The robot (its standing pose is the hold before any estimate).
    sensor_timeout : float
        Age of the older input stream beyond which the estimate is stale [s].

    """

    def __init__(self, model, sensor_timeout: float):
        self._timeout = sensor_timeout
        self._nominal = nominal_state(model)
        self._last_good = None

    def reset(self) -> None:
        """Forget the last good estimate."""
        self._last_good = None

    @property
    def hold_state(self) -> EstimatedState:
        """Return the state of the safe command: the last good estimate, else the nominal."""
        return self._last_good if self._last_good is not None else self._nominal

    def stale_reason(self, now: float, state: Optional[EstimatedState]) -> Optional[str]:
        """
        Return why ``state`` may not be fed back at ``now``, or None if it is fresh.

        A non-finite estimate counts as none; a finite one becomes the last
        good estimate (even if it is too old).
        """
        if state is not None and not finite_state(state):
            state = None
        if state is None:
            return 'no sensor data'
        self._last_good = state
        if now - state.oldest_stamp > self._timeout:
            return (f'sensors stale: joint age {now - state.joint_stamp:.3g} s, '
                    f'IMU age {now - state.imu_stamp:.3g} s > '
                    f'{self._timeout:.3g} s; zero hip torque, knee gravity hold')
        return None
