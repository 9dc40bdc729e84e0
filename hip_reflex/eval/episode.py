"""
One recorded push-recovery episode and its measures, ROS-free.

An :class:`Episode` holds the ground-truth trajectory after the push (time
from the push, CoM position relative to the foot, CoM velocity, trunk pitch
and rate, CoM height), the total hip torque on the trunk that was commanded
(``tau = -(u_left_hip + u_right_hip)``, docs/conventions.md), the detected
disturbance and the planned primitive.  :func:`measure` turns it into the
numbers of the report:

- recovered: the recovery test of :mod:`hip_reflex.eval.recovery` holds
  and the robot did not fall; the recovery time is from the push to the
  moment the test holds from;
- peak ``|tau|``, peak ``|theta|``, final ``S``, ``theta``, ``theta_dot``.
"""

from dataclasses import dataclass, field
import math
from typing import Dict, Optional, Tuple

from hip_reflex.errors import InvalidInput
from hip_reflex.eval.recovery import HOLD, RECOVERY, settled_since
import numpy as np

#: The recovery test's bounds and hold (one test: :mod:`hip_reflex.eval.recovery`).
RECOVERED_S, RECOVERED_THETA, RECOVERED_THETA_DOT = RECOVERY  # [m/s], [rad], [rad/s]
MIN_SETTLED = HOLD  # [s]


class EpisodeError(InvalidInput):
    """Malformed episode data (the message names the field)."""


@dataclass(frozen=True)
class Push:
    """
    The disturbance of a scenario, applied as the state right after the push.

    Attributes
    ----------
    dx : float
        CoM displacement relative to the foot [m].
    dx_dot : float
        CoM velocity [m/s].
    dtheta_dot : float
        Trunk pitch rate [rad/s].
    pitch : float
        Trunk pitch [rad].

    """

    dx: float = 0.0
    dx_dot: float = 0.0
    dtheta_dot: float = 0.0
    pitch: float = 0.0

    def __post_init__(self):
        for name in ('dx', 'dx_dot', 'dtheta_dot', 'pitch'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise EpisodeError(f'Push.{name} must be a finite number, got {value!r}')
            object.__setattr__(self, name, float(value))

    def describe(self) -> str:
        """Return a short human-readable description."""
        parts = []
        if self.dx:
            parts.append(f'dx = {self.dx:g} m')
        if self.dx_dot:
            parts.append(f'dx_dot = {self.dx_dot:g} m/s')
        if self.dtheta_dot:
            parts.append(f'dtheta_dot = {self.dtheta_dot:g} rad/s')
        if self.pitch:
            parts.append(f'pitch = {self.pitch:g} rad')
        return ', '.join(parts) if parts else 'none'


@dataclass(frozen=True)
class PlanInfo:
    """
    The primitive the reflex planned for the push.

    Attributes
    ----------
    kind : str
        'STB', 'ATB', 'UTB', 'PRATT', 'BEST_EFFORT', ...
    start : float
        Time of the plan's t = 0, from the push [s].
    T : float
        Duration [s].
    a, b : float
        Switching fractions (torque flips at aT and bT).
    solve_time_us : float
        Solver time reported by the reflex [us] (nan if unknown).

    """

    kind: str
    start: float
    T: float
    a: float
    b: float
    solve_time_us: float = math.nan

    def switch_times(self) -> Tuple[float, float, float]:
        """Return the times of the switches and of the end, from the push [s]."""
        return (self.start + self.a * self.T, self.start + self.b * self.T,
                self.start + self.T)


@dataclass
class Episode:
    """
    What one scenario under one controller did.

    Attributes
    ----------
    scenario, controller : str
        Keys of the scenario and controller tables.
    push : Push
        The disturbance.
    omega : float
        sqrt(g / z0) of the model used to compute S [1/s].
    t : ndarray
        Ground-truth times from the push [s].
    x, x_dot, theta, theta_dot, z : ndarray
        CoM x relative to the foot [m], CoM velocity [m/s], trunk pitch [rad],
        pitch rate [rad/s], CoM height [m].
    command_t, tau : ndarray
        Times from the push [s] and total hip torque on the trunk [N m] of
        the effort commands.
    disturbance : dict
        The classifier's report ({label: value}); empty if none.
    plan : PlanInfo or None
        The first planned primitive.
    fell : bool
        The simulator reported a fall (or the pitch left the fall limit).
    wall_time : float
        Wall-clock time of the episode [s].
    note : str
        Anything worth saying in the report (e.g. why a controller was skipped).
    files : dict
        Output files by role ('bag', 'phase', 'series', 'snapshot').

    """

    scenario: str
    controller: str
    push: Push
    omega: float
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x_dot: np.ndarray = field(default_factory=lambda: np.zeros(0))
    theta: np.ndarray = field(default_factory=lambda: np.zeros(0))
    theta_dot: np.ndarray = field(default_factory=lambda: np.zeros(0))
    z: np.ndarray = field(default_factory=lambda: np.zeros(0))
    command_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tau: np.ndarray = field(default_factory=lambda: np.zeros(0))
    disturbance: Dict[str, float] = field(default_factory=dict)
    plan: Optional[PlanInfo] = None
    fell: bool = False
    wall_time: float = math.nan
    note: str = ''
    files: Dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        if not (isinstance(self.omega, (int, float)) and math.isfinite(self.omega)
                and self.omega > 0.0):
            raise EpisodeError(f'omega must be finite and > 0, got {self.omega!r}')
        self.set_truth(self.t, self.x, self.x_dot, self.theta, self.theta_dot, self.z)
        self.set_commands(self.command_t, self.tau)

    def set_truth(self, t, x, x_dot, theta, theta_dot, z) -> None:
        """Set the ground-truth arrays (equal lengths, finite, time increasing)."""
        values = (t, x, x_dot, theta, theta_dot, z)
        arrays = [np.asarray(v, dtype=float).reshape(-1) for v in values]
        names = ('t', 'x', 'x_dot', 'theta', 'theta_dot', 'z')
        for name, arr in zip(names, arrays):
            if arr.shape != arrays[0].shape:
                raise EpisodeError(f'{name} has {arr.size} samples, t has {arrays[0].size}')
            if not np.all(np.isfinite(arr)):
                raise EpisodeError(f'{name} has non-finite samples')
        if arrays[0].size > 1 and np.any(np.diff(arrays[0]) <= 0.0):
            raise EpisodeError('t must be strictly increasing')
        self.t, self.x, self.x_dot, self.theta, self.theta_dot, self.z = arrays

    def set_commands(self, command_t, tau) -> None:
        """Set the commanded hip torque series (equal lengths, finite)."""
        command_t = np.asarray(command_t, dtype=float).reshape(-1)
        tau = np.asarray(tau, dtype=float).reshape(-1)
        if command_t.shape != tau.shape:
            raise EpisodeError(f'tau has {tau.size} samples, command_t has {command_t.size}')
        if not (np.all(np.isfinite(command_t)) and np.all(np.isfinite(tau))):
            raise EpisodeError('command_t and tau must be finite')
        self.command_t, self.tau = command_t, tau

    @property
    def s(self) -> np.ndarray:
        """Return the stable offset S = omega x + x_dot [m/s] of the ground truth."""
        return self.omega * self.x + self.x_dot


@dataclass(frozen=True)
class Measures:
    """
    The numbers of one episode (nan where undefined).

    Attributes
    ----------
    recovered : bool
    recovery_time : float
        [s] from the push; nan if not recovered.
    peak_tau : float
        Peak |tau| commanded [N m].
    peak_theta : float
        Peak |theta| [rad].
    final_s, final_theta, final_theta_dot : float
        Errors at the end [m/s], [rad], [rad/s].
    duration : float
        Length of the recorded trajectory [s].

    """

    recovered: bool
    recovery_time: float
    peak_tau: float
    peak_theta: float
    final_s: float
    final_theta: float
    final_theta_dot: float
    duration: float

    @property
    def outcome(self) -> str:
        """Return 'recovered', 'FELL' or 'not settled'."""
        return 'recovered' if self.recovered else 'not settled'


def recovery_time(episode: Episode) -> float:
    """
    Return the time from the push from which the recovery test holds to the end.

    nan if the robot fell, there is no data, or the test has not held for
    :data:`~hip_reflex.eval.recovery.HOLD` at the end.
    """
    if episode.fell:
        return math.nan
    since = settled_since(episode.t, episode.s, episode.theta, episode.theta_dot)
    return math.nan if since is None else since


def measure(episode: Episode) -> Measures:
    """Return the :class:`Measures` of an episode."""
    rec = recovery_time(episode)
    has = episode.t.size > 0
    return Measures(
        recovered=not math.isnan(rec),
        recovery_time=rec,
        peak_tau=float(np.max(np.abs(episode.tau))) if episode.tau.size else math.nan,
        peak_theta=float(np.max(np.abs(episode.theta))) if has else math.nan,
        final_s=float(episode.s[-1]) if has else math.nan,
        final_theta=float(episode.theta[-1]) if has else math.nan,
        final_theta_dot=float(episode.theta_dot[-1]) if has else math.nan,
        duration=float(episode.t[-1] - episode.t[0]) if has else 0.0)


def outcome(episode: Episode, measures: Measures) -> str:
    """Return 'recovered', 'FELL', 'not settled' or 'skipped'."""
    if episode.t.size == 0:
        return 'skipped'
    if episode.fell:
        return 'FELL'
    return measures.outcome
