"""
What a live push trial is given and what it measures.

:class:`Push` is one push on the running robot (an impulse on
``/sim_bridge/impulse`` or a wrench on ``/push``), :data:`PAPER_PUSHES` the
paper's pushes as such; :class:`TrialResult` holds what one push's trial
recorded, :func:`evaluate_trial` judges it on the ground truth (fall, peak
pitch, recovery time with :func:`hip_reflex.eval.evaluation.recovery_time`)
and :func:`summarize` counts a list of them.
"""

from dataclasses import dataclass, field
import math
from typing import Dict, List, Optional, Sequence, Tuple

from hip_reflex.control.control_defaults import IDENTIFIED
from hip_reflex.eval.evaluation import recovery_time
from sim_bridge.config import FALL_COM_HEIGHT, FALL_PITCH_LIMIT

__all__ = ['FALL_COM_HEIGHT', 'FALL_PITCH', 'PAPER_PUSHES', 'Push', 'TrialResult',
           'evaluate_trial', 'summarize']

#: |trunk pitch| [rad] counted as a fall, with FALL_COM_HEIGHT [m] (the simulator's).
FALL_PITCH = FALL_PITCH_LIMIT


@dataclass(frozen=True)
class Push:
    """
    One push on a running robot.

    Attributes
    ----------
    kind : str
        ``'impulse'`` (``/sim_bridge/impulse``: instantaneous velocity change)
        or ``'wrench'`` (``/push``: force and torque on the trunk for the
        simulator's ``push_duration``).
    delta_x_dot : float
        Impulse: change of the trunk's forward velocity [m/s].
    delta_theta_dot : float
        Impulse: change of the trunk pitch rate [rad/s].
    force_x : float
        Wrench: forward force [N] (world frame).
    torque_y : float
        Wrench: pitch torque [N m] (world frame).

    """

    kind: str = 'impulse'
    delta_x_dot: float = 0.0  # [m/s]
    delta_theta_dot: float = 0.0  # [rad/s]
    force_x: float = 0.0  # [N]
    torque_y: float = 0.0  # [N m]

    def __post_init__(self):
        if self.kind not in ('impulse', 'wrench'):
            raise ValueError(f"Push.kind must be 'impulse' or 'wrench', got {self.kind!r}")
        for name in ('delta_x_dot', 'delta_theta_dot', 'force_x', 'torque_y'):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f'Push.{name} must be finite, got {getattr(self, name)!r}')

    def label(self) -> str:
        """Return a short description."""
        if self.kind == 'impulse':
            return f'impulse (dx_dot {self.delta_x_dot:g} m/s, dtheta_dot ' \
                   f'{self.delta_theta_dot:g} rad/s)'
        return f'wrench (F_x {self.force_x:g} N, tau_y {self.torque_y:g} N m)'


def _paper_pushes():
    """Return the paper's pushes (section 5) on a standing robot, as impulses and wrenches."""
    from hip_reflex.model.robot_model import RobotModel
    from sim_bridge.bridge_config import BridgeConfig
    # A wrench held for the simulator's push_duration T changes the CoM velocity by about
    # F T / M (M: trunk and legs) and the pitch rate by tau T / J (J: the identified
    # effective inertia, the legs swinging along).
    mass, duration = RobotModel().total_mass, BridgeConfig().push_duration
    return {'STB': Push('impulse', 0.2, 0.0), 'UTB': Push('impulse', 0.2, 0.5),
            'trunk': Push('impulse', 0.0, 1.0),
            'STB wrench': Push('wrench', force_x=0.2 * mass / duration),
            'trunk wrench': Push('wrench', torque_y=1.0 * IDENTIFIED.inertia / duration)}


#: The paper's STB and UTB pushes (0.2 m/s; 0.5 rad/s) and a trunk push of 1 rad/s as
#: impulses, and the STB and trunk pushes as wrenches of the simulator's push_duration.
PAPER_PUSHES: Dict[str, Push] = _paper_pushes()


@dataclass
class TrialResult:
    """What one trial measured (times in simulated seconds unless named ``wall``)."""

    push: Push
    mode: str
    controller: str
    push_stamp: float = math.nan  # [s] sim time the simulator applied the push
    recovery_time: Optional[float] = None  # [s] from the push; None: not recovered
    fell: bool = False
    peak_pitch: float = math.nan  # [rad] |theta| after the push
    max_speed: float = 0.0  # [m/s] largest |CoM velocity| seen (the whole launch)
    max_height: float = 0.0  # [m] highest CoM seen (the whole launch)
    truth: List[Tuple[float, float, float, float, float, float]] = field(default_factory=list)
    commands: List[Tuple[float, Tuple[float, ...]]] = field(default_factory=list)
    diagnostics: Dict[str, List[Tuple[int, str, Dict[str, str]]]] = field(default_factory=dict)
    final_command: Optional[Tuple[float, ...]] = None  # the last command after SIGINT
    exit_codes: Dict[str, Optional[int]] = field(default_factory=dict)
    tracebacks: Dict[str, int] = field(default_factory=dict)
    logs: Dict[str, str] = field(default_factory=dict)
    cpu_percent: Dict[str, float] = field(default_factory=dict)  # per process, this push
    wall_time: float = 0.0  # [s]

    @property
    def recovered(self) -> bool:
        """Return whether the robot recovered and did not fall."""
        return not self.fell and self.recovery_time is not None

    @property
    def clean_exit(self) -> bool:
        """Return whether both processes exited with 0 and printed no traceback."""
        return (all(code == 0 for code in self.exit_codes.values())
                and not any(self.tracebacks.values()))

    def count(self, node: str, key: str) -> float:
        """Return the last value of diagnostic ``key`` reported by ``node`` (NaN if none)."""
        for _, _, values in reversed(self.diagnostics.get(node, [])):
            if key in values:
                try:
                    return float(values[key])
                except ValueError:
                    return math.nan
        return math.nan

    def messages(self, node: str) -> List[str]:
        """Return the distinct status messages ``node`` reported, in order."""
        seen = []
        for _, message, _ in self.diagnostics.get(node, []):
            if message not in seen:
                seen.append(message)
        return seen


def evaluate_trial(result: TrialResult, omega: float, hold: float) -> None:
    """Set ``fell``, ``peak_pitch`` and ``recovery_time`` of ``result`` from its ground truth."""
    import numpy as np
    rows = [r for r in result.truth if r[0] >= result.push_stamp - 1e-9]
    if not rows or not math.isfinite(result.push_stamp):
        result.fell = True
        return
    arr = np.asarray(rows, dtype=float)
    result.peak_pitch = float(np.max(np.abs(arr[:, 3])))
    result.fell = bool(np.any(np.abs(arr[:, 3]) > FALL_PITCH)
                       or np.any(arr[:, 5] < FALL_COM_HEIGHT))
    if result.fell:
        return
    settled = recovery_time(arr[:, 0], arr[:, 1:5], omega, hold=hold)
    result.recovery_time = None if settled is None else settled - result.push_stamp


def summarize(results: Sequence[TrialResult]) -> Dict[str, object]:
    """Return counts and the median recovery time of a list of trials."""
    import statistics
    times = [r.recovery_time for r in results if r.recovered]
    return {'trials': len(results), 'recovered': sum(r.recovered for r in results),
            'fell': sum(r.fell for r in results),
            'median_recovery_s': statistics.median(times) if times else None,
            'clean_exits': sum(r.clean_exit for r in results)}
