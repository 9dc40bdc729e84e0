"""
When to step the physics: wall-clock pacing and lockstep (ROS-free).

Two ways of running the simulated robot (docs/simulation.md):

``realtime``
    Like a robot: the simulation time follows the wall clock. A periodic
    timer asks :class:`RealtimePacer` how many physics steps are due; if the
    process fell behind by more than ``max_catch_up_steps`` the rest is
    dropped (the simulation slows down instead of bursting).
``lockstep``
    After the state of tick k is published, tick k+1 is stepped only once a
    command arrived, or after ``lockstep_timeout`` seconds of wall time
    (:class:`LockstepGate`). Deterministic, and as fast as the controller.

:class:`RealTimeFactorMeter` measures the achieved real-time factor
(simulated seconds per wall-clock second) for diagnostics.

All times are plain floats [s] passed in by the caller, so the logic is
testable without a clock.
"""

import math
from typing import Optional


def _check_positive(name: str, value: float) -> float:
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not math.isfinite(value) or value <= 0.0):
        raise ValueError(f'{name} must be finite and > 0, got {value!r}')
    return float(value)


class RealtimePacer:
    """
    Count the physics steps due so that simulation time tracks wall time.

    The target simulation time is
    ``sim_start + real_time_factor * (wall_now - wall_start)``; the steps due
    are the whole time steps between the current simulation time and it.

    Parameters
    ----------
    time_step : float
        Physics step [s], > 0.
    max_catch_up_steps : int
        Most steps returned by one call, >= 1. When more are due, the excess
        is dropped (counted in :attr:`dropped_steps`) and the schedule shifted.
    real_time_factor : float
        Target simulated seconds per wall second, > 0 (1.0 is real time).

    Raises
    ------
    ValueError
        If a parameter is out of range.

    """

    def __init__(self, time_step: float, max_catch_up_steps: int = 10,
                 real_time_factor: float = 1.0):
        self.time_step = _check_positive('time_step', time_step)  # [s]
        if (isinstance(max_catch_up_steps, bool) or int(max_catch_up_steps) != max_catch_up_steps
                or max_catch_up_steps < 1):
            raise ValueError(
                f'max_catch_up_steps must be an integer >= 1, got {max_catch_up_steps!r}')
        self.max_catch_up_steps = int(max_catch_up_steps)
        self.real_time_factor = _check_positive('real_time_factor', real_time_factor)
        self.dropped_steps = 0
        self._wall_start: Optional[float] = None  # [s]
        self._sim_start = 0.0  # [s]

    def start(self, wall_now: float, sim_now: float) -> None:
        """(Re)anchor the schedule: ``sim_now`` corresponds to ``wall_now``."""
        self._wall_start = float(wall_now)
        self._sim_start = float(sim_now)

    def steps_due(self, wall_now: float, sim_now: float) -> int:
        """
        Return how many physics steps to take now (0 to ``max_catch_up_steps``).

        Parameters
        ----------
        wall_now : float
            Current wall-clock (monotonic) time [s].
        sim_now : float
            Current simulation time [s].

        Returns
        -------
        int
            Number of steps; the first call after construction anchors the
            schedule and returns 0.

        """
        if self._wall_start is None:
            self.start(wall_now, sim_now)
            return 0
        target_sim = self._sim_start + self.real_time_factor * (wall_now - self._wall_start)
        # The small tolerance keeps a step that is due "exactly now" from being
        # lost to floating-point rounding of the accumulated times.
        due = math.floor((target_sim - sim_now) / self.time_step + 1e-6)
        if due <= 0:
            return 0
        if due > self.max_catch_up_steps:
            excess = due - self.max_catch_up_steps
            self.dropped_steps += excess
            # Shift the schedule so the dropped steps are not owed forever.
            self._wall_start += excess * self.time_step / self.real_time_factor
            due = self.max_catch_up_steps
        return int(due)


class LockstepGate:
    """
    Lockstep rule: step once a command arrived, or after a wall-clock timeout.

    Call :meth:`published` after each state publication (tick k); then
    :meth:`on_command` returns True for the first command that arrives, and
    :meth:`timeout_due` returns True once ``timeout`` seconds passed without
    one. Either consumes the wait: exactly one step per published state.

    Parameters
    ----------
    timeout : float
        Longest wall-clock wait for a command [s], > 0.

    Raises
    ------
    ValueError
        If ``timeout`` is not finite and positive.

    """

    def __init__(self, timeout: float):
        self.timeout = _check_positive('lockstep_timeout', timeout)  # [s]
        self.timeout_count = 0
        self.command_count = 0
        self._published_at: Optional[float] = None  # [s] wall; None = not waiting

    @property
    def waiting(self) -> bool:
        """Return True while a published state waits for its command."""
        return self._published_at is not None

    def published(self, wall_now: float) -> None:
        """Record that the state of the current tick was published at ``wall_now``."""
        self._published_at = float(wall_now)

    def on_command(self) -> bool:
        """Return True (step now) if a published state was waiting for this command."""
        if self._published_at is None:
            return False
        self._published_at = None
        self.command_count += 1
        return True

    def seconds_until_timeout(self, wall_now: float) -> Optional[float]:
        """Return the wall time left before the timeout [s], or None if not waiting."""
        if self._published_at is None:
            return None
        return max(0.0, self._published_at + self.timeout - float(wall_now))

    def timeout_due(self, wall_now: float) -> bool:
        """Return True (step now, without a new command) if the wait timed out."""
        left = self.seconds_until_timeout(wall_now)
        if left is None or left > 0.0:
            return False
        self._published_at = None
        self.timeout_count += 1
        return True


class RealTimeFactorMeter:
    """Real-time factor between successive samples: Δ(sim time) / Δ(wall time)."""

    def __init__(self):
        self._last: Optional[tuple] = None  # (wall [s], sim [s])

    def sample(self, wall_now: float, sim_now: float) -> Optional[float]:
        """
        Record a sample and return the factor since the previous one.

        Returns
        -------
        float or None
            Simulated seconds per wall second since the previous sample; None
            for the first sample or if no wall time passed.

        """
        previous = self._last
        self._last = (float(wall_now), float(sim_now))
        if previous is None:
            return None
        wall_elapsed = self._last[0] - previous[0]
        if wall_elapsed <= 0.0:
            return None
        return (self._last[1] - previous[1]) / wall_elapsed
