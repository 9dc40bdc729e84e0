"""
Push detection with hysteresis, ROS-free.

:class:`PushDetector` watches the estimated state and emits one
:class:`DisturbanceEvent` per push:

* **armed** -> a push is detected when ``|S| > s_trigger`` or
  ``|theta_dot| > theta_dot_trigger`` or ``|theta| > theta_trigger``
  (``S = omega x + x_dot``) has held for ``trigger_hold`` seconds (0: at the
  first sample).  ``theta_trigger`` is an addition to the issue's ``|S|`` and
  ``|theta_dot|``: a trunk pitched at rest (the paper's ATB scenario) has
  neither.  The detector is then *disarmed*.
* **disarmed** -> re-armed once ``|S| < s_clear``, ``|theta| < theta_clear``
  and ``|theta_dot| < theta_dot_clear`` have held together for ``clear_hold``
  seconds (the recovered state).
* **a new push while disarmed** (e.g. during a primitive) is an impulsive
  change that the model cannot explain: over the last ``jump_window`` seconds
  ``|dS|`` exceeds ``omega (|S| + Phi) dt`` (the most ``tau_max`` and the
  LIPFM drift can do, from ``S_dot = omega S - tau / (m z0)``) by more than
  ``s_jump``, or ``|d theta_dot|`` exceeds ``sigma dt`` by more than
  ``theta_dot_jump``.  It emits a new event (the commander re-plans from it).
  Events are at least ``jump_window`` apart.

Each event freezes the state at detection, its ``S0`` and its Table 1
classification (:func:`hip_reflex.model.table1.classify_disturbance`).
"""

from collections import deque
from dataclasses import dataclass
import math
from typing import Any, Callable, Optional

from hip_reflex.estimation.estimator import EstimatedState
from hip_reflex.model.lipfm import LipfmState

#: Slack for comparing stamp differences with hold times [s] (stamps are sums
#: of float periods, e.g. 0.015 - 0.01 < 0.005 in binary floating point).
_TIME_EPS = 1e-9


@dataclass(frozen=True)
class DetectorConfig:
    """
    Thresholds and times of :class:`PushDetector`.

    Attributes
    ----------
    s_trigger, s_clear : float
        ``|S|`` trigger and clear thresholds [m/s], ``s_clear < s_trigger``.
    theta_dot_trigger, theta_dot_clear : float
        ``|theta_dot|`` thresholds [rad/s].
    theta_trigger, theta_clear : float
        ``|theta|`` thresholds [rad]; ``theta_trigger`` may be ``inf`` (off).
    trigger_hold : float
        Time the trigger condition must persist [s] (0: immediate).
    clear_hold : float
        Time the recovered condition must persist before re-arming [s].
    jump_window : float
        Window of the new-push (jump) test [s], > 0; also the shortest time
        between two events.
    s_jump : float
        Unexplained ``|dS|`` [m/s] within the window that counts as a new push.
    theta_dot_jump : float
        Unexplained ``|d theta_dot|`` [rad/s] that counts as a new push.
    classify_offset_tol, classify_theta_tol, classify_theta_dot_tol : float
        Tolerances handed to :func:`hip_reflex.model.table1.classify_disturbance`:
        ``|S0|`` [m/s], ``|theta0|`` [rad] and ``|theta_dot0|`` [rad/s] at or
        below which the horizontal motion / the posture count as undisturbed,
        so that a measured push through the CoM (trunk pitch and rate at the
        sensor noise level) is classified as STB, case 2 or 7.  The commander
        still plans from the exact measured state.

    Defaults: the clear thresholds are the recovery test of
    :mod:`hip_reflex.eval.recovery`; the classification tolerances equal the
    clear thresholds.

    """

    s_trigger: float = 0.03  # [m/s]
    s_clear: float = 0.01  # [m/s]
    theta_dot_trigger: float = 0.2  # [rad/s]
    theta_dot_clear: float = 0.05  # [rad/s]
    theta_trigger: float = 0.1  # [rad]
    theta_clear: float = 0.01  # [rad]
    trigger_hold: float = 0.0  # [s]
    clear_hold: float = 0.2  # [s]
    jump_window: float = 0.02  # [s]
    s_jump: float = 0.05  # [m/s]
    theta_dot_jump: float = 0.3  # [rad/s]
    classify_offset_tol: float = 0.01  # [m/s]
    classify_theta_tol: float = 0.01  # [rad]
    classify_theta_dot_tol: float = 0.05  # [rad/s]

    def __post_init__(self):
        for name, value in self.__dict__.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
                raise ValueError(f'DetectorConfig.{name} must be a number, got {value!r}')
            if value < 0.0 or (math.isinf(value) and name != 'theta_trigger'):
                raise ValueError(f'DetectorConfig.{name} must be finite and >= 0, got {value!r}')
        for name in ('s_trigger', 's_clear', 'theta_dot_trigger', 'theta_dot_clear',
                     'theta_trigger', 'theta_clear', 'jump_window', 's_jump', 'theta_dot_jump'):
            if getattr(self, name) <= 0.0:
                raise ValueError(f'DetectorConfig.{name} must be > 0, got {getattr(self, name)!r}')
        for trig, clear in (('s_trigger', 's_clear'), ('theta_dot_trigger', 'theta_dot_clear'),
                            ('theta_trigger', 'theta_clear')):
            if not getattr(self, clear) < getattr(self, trig):
                raise ValueError(f'DetectorConfig.{clear} ({getattr(self, clear)!r}) must be '
                                 f'below {trig} ({getattr(self, trig)!r}) for hysteresis')


@dataclass(frozen=True)
class DisturbanceEvent:
    """
    One detected push.

    Attributes
    ----------
    stamp : float
        Stamp of the state at detection [s] (the primitive's start stamp).
    state : EstimatedState
        The frozen state at detection.
    initial : hip_reflex.model.lipfm.LipfmState
        Its LIPFM part ``(x, x_dot, theta, theta_dot)``.
    s0 : float
        Stable offset ``S0 = omega x + x_dot`` [m/s].
    case : int
        Table 1 case (1-8; 0 = none).
    kind : str or None
        Primitive kind Table 1 assigns ('STB', 'ATB', 'UTB').
    sign : int
        The primitive's sign.
    recoverable : bool
        ``|S0| < Phi`` (Eq. 13).
    margin : float
        ``1 - |S0| / Phi``.
    trigger : str
        ``'threshold'`` (armed detector) or ``'jump'`` (new push while disarmed).
    classification : hip_reflex.model.table1.Disturbance
        The full Table 1 result.

    """

    stamp: float
    state: EstimatedState
    initial: Any
    s0: float
    case: int
    kind: Optional[str]
    sign: int
    recoverable: bool
    margin: float
    trigger: str
    classification: Any


class PushDetector:
    """
    Detect pushes from the estimated state, once per push.

    Parameters
    ----------
    params : hip_reflex.model.lipfm.LipfmParams
        The robot's LIPFM parameters (omega, Phi, sigma).
    config : DetectorConfig
        Thresholds and times.
    classifier : callable, optional
        ``classifier(lipfm_state, params, offset_tol=, theta_tol=,
        theta_dot_tol=)`` returning an object with ``case, kind, sign,
        recoverable, margin``; default
        :func:`hip_reflex.model.table1.classify_disturbance`.

    """

    def __init__(self, params, config: DetectorConfig = DetectorConfig(),
                 classifier: Optional[Callable] = None):
        if not isinstance(config, DetectorConfig):
            raise TypeError(f'config must be a DetectorConfig, got {config!r}')
        if classifier is None:
            from hip_reflex.model.table1 import classify_disturbance as classifier
        self._params = params
        self._omega = float(params.omega)
        self._phi = float(params.phi)
        self._sigma = float(params.sigma)
        self._config = config
        self._classify = classifier
        self.reset()

    def reset(self):
        """Arm the detector and forget the history."""
        self._armed = True
        self._trigger_since = None
        self._clear_since = None
        self._last_stamp = None
        self._last_event_stamp = None
        self._history = deque()  # (stamp, S, theta_dot)
        self._events = 0

    @property
    def armed(self) -> bool:
        """Return whether the next threshold crossing counts as a new push."""
        return self._armed

    @property
    def event_count(self) -> int:
        """Return the number of events emitted since the last reset."""
        return self._events

    def stable_offset(self, state) -> float:
        """Return ``S = omega x + x_dot`` [m/s] of a state (paper Eq. 6)."""
        return self._omega * state.x + state.x_dot

    def update(self, state: EstimatedState, offset: float = 0.0) -> Optional[DisturbanceEvent]:
        """
        Take the latest estimate; return a :class:`DisturbanceEvent` or None.

        A state older than the previous one is ignored (returns None).

        Parameters
        ----------
        state : EstimatedState
            The latest estimate.
        offset : float
            Where the CoM is off the estimate's ``x`` [m] (the Commander's
            payload estimate, ``hip_reflex.control.payload``; 0: as estimated).
            ``S`` and the event's ``initial`` and ``s0`` are about ``x + offset``:
            a robot at rest with its CoM over the feet is not a push.

        Raises
        ------
        ValueError
            If the state holds a non-finite value.

        """
        cfg = self._config
        stamp = state.stamp
        for value in (stamp, state.x, state.x_dot, state.theta, state.theta_dot):
            if not math.isfinite(value):
                raise ValueError(f'PushDetector.update: non-finite state {state!r}')
        if not math.isfinite(offset):
            raise ValueError(f'PushDetector.update: non-finite offset {offset!r}')
        if self._last_stamp is not None and stamp < self._last_stamp:
            return None
        self._last_stamp = stamp
        x = state.x + offset
        s = self._omega * x + state.x_dot
        abs_s, abs_theta, abs_rate = abs(s), abs(state.theta), abs(state.theta_dot)

        history = self._history
        history.append((stamp, s, state.theta_dot))
        while stamp - history[0][0] > cfg.jump_window:
            history.popleft()

        if self._armed:
            triggered = (abs_s > cfg.s_trigger or abs_rate > cfg.theta_dot_trigger
                         or abs_theta > cfg.theta_trigger)
            if not triggered:
                self._trigger_since = None
                return None
            if self._trigger_since is None:
                self._trigger_since = stamp
            if stamp - self._trigger_since < cfg.trigger_hold - _TIME_EPS:
                return None
            return self._emit(state, x, s, 'threshold')

        # Disarmed: re-arm after a recovered spell, or catch a new push.
        if abs_s < cfg.s_clear and abs_theta < cfg.theta_clear and abs_rate < cfg.theta_dot_clear:
            if self._clear_since is None:
                self._clear_since = stamp
            if stamp - self._clear_since >= cfg.clear_hold - _TIME_EPS:
                self._armed = True
                self._trigger_since = None
                self._clear_since = None
            return None
        self._clear_since = None
        if stamp - self._last_event_stamp < cfg.jump_window - _TIME_EPS:
            return None
        # Against the previous sample (an impulse) and the window's oldest (a push
        # spread over a few ticks).
        for old_stamp, old_s, old_rate in (history[-2] if len(history) > 1 else history[0],
                                           history[0]):
            dt = stamp - old_stamp
            s_bound = self._omega * (max(abs_s, abs(old_s)) + self._phi) * dt
            if (abs(s - old_s) - s_bound > cfg.s_jump
                    or abs(state.theta_dot - old_rate) - self._sigma * dt > cfg.theta_dot_jump):
                return self._emit(state, x, s, 'jump')
        return None

    def _emit(self, state, x, s, trigger):
        initial = LipfmState(x, state.x_dot, state.theta, state.theta_dot)
        cfg = self._config
        result = self._classify(initial, self._params, offset_tol=cfg.classify_offset_tol,
                                theta_tol=cfg.classify_theta_tol,
                                theta_dot_tol=cfg.classify_theta_dot_tol)
        self._armed = False
        self._trigger_since = None
        self._clear_since = None
        self._last_event_stamp = state.stamp
        self._history.clear()
        self._history.append((state.stamp, s, state.theta_dot))
        self._events += 1
        return DisturbanceEvent(
            stamp=state.stamp, state=state, initial=initial, s0=s, case=result.case,
            kind=result.kind, sign=result.sign, recoverable=bool(result.recoverable),
            margin=float(result.margin), trigger=trigger, classification=result)
