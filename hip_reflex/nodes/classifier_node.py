"""
``disturbance_classifier``: estimates the LIPFM state and detects pushes.

Every tick it publishes the estimated state on ``~/state`` (labelled
Float64MultiArray, ``STATE_LABELS``).  The push detector
(``hip_reflex.estimation.detector``: thresholds on |S|, |theta| and |theta_dot| with
hysteresis, and a jump test for a new push while disarmed) fires once per
push; the state of that tick is frozen, classified by Table 1
(``hip_reflex.model.table1.classify_disturbance`` with the tolerances
``classification.*``) and published once on
``~/disturbance`` (``DISTURBANCE_LABELS``).  In ``reflex_node`` the same
:class:`~hip_reflex.nodes.report.DisturbanceReport` is handed in-process to
the generator within the same tick.  The detector re-arms once the robot is
recovered (below the clear thresholds for ``detection.clear_hold``).
"""

from dataclasses import dataclass
from typing import Optional

from hip_reflex.estimation.detector import DetectorConfig, PushDetector
from hip_reflex.nodes import diagnostics as diag
from hip_reflex.nodes.conversions import make_estimator, state_to_msg
from hip_reflex.nodes.layouts import LabelledArray, STATE_LABELS
from hip_reflex.nodes.managed import ManagedNode
from hip_reflex.nodes.params import ParameterRejected, ParamSpec, ValidatedParameters
from hip_reflex.nodes.report import DisturbanceReport
from hip_reflex.nodes.sensor_input import SensorInput
from hip_reflex.nodes.shared import shared_config_from, SHARED_SPECS, SharedConfig
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

_DETECTION = (
    ('s_trigger', 'm/s', '|S| above which a push is detected (armed detector)'),
    ('s_clear', 'm/s', '|S| below which the robot counts as recovered (re-arm); '
     '< detection.s_trigger'),
    ('theta_dot_trigger', 'rad/s', '|theta_dot| above which a push is detected'),
    ('theta_dot_clear', 'rad/s', '|theta_dot| below which the robot counts as recovered'),
    ('theta_trigger', 'rad', '|theta| above which a push is detected'),
    ('theta_clear', 'rad', '|theta| below which the robot counts as recovered'),
    ('trigger_hold', 's', 'Time the trigger condition must persist (0: immediate)'),
    ('clear_hold', 's', 'Time the recovered condition must persist before re-arming'),
    ('jump_window', 's', 'Window of the new-push-while-disarmed test; also the shortest '
     'time between two detections'),
    ('s_jump', 'm/s', 'Change of S in the window beyond what tau_max explains that counts '
     'as a new push'),
    ('theta_dot_jump', 'rad/s', 'Change of theta_dot in the window beyond what tau_max '
     'explains that counts as a new push'),
)
_DEFAULT_DETECTOR = DetectorConfig()

CLASSIFIER_SPECS = SHARED_SPECS + tuple(
    ParamSpec(f'detection.{name}', float(getattr(_DEFAULT_DETECTOR, name)), text, units,
              0.0, 100.0)
    for name, units, text in _DETECTION) + (
    ParamSpec('classification.offset_tol', _DEFAULT_DETECTOR.classify_offset_tol,
              '|S0| at or below which Table 1 counts the horizontal motion as undisturbed',
              'm/s', 0.0, 10.0),
    ParamSpec('classification.theta_tol', _DEFAULT_DETECTOR.classify_theta_tol,
              '|theta0| at or below which (with classification.theta_dot_tol) the posture '
              'counts as undisturbed', 'rad', 0.0, 3.2),
    ParamSpec('classification.theta_dot_tol', _DEFAULT_DETECTOR.classify_theta_dot_tol,
              '|theta_dot0| at or below which the posture counts as undisturbed', 'rad/s',
              0.0, 100.0),
)


def _no_offset(estimate):
    """Return 0.0: the classifier alone detects on the estimated CoM."""
    return 0.0


#: ROS parameter -> DetectorConfig field.
_DETECTOR_FIELDS = {f'detection.{name}': name for name, _, _ in _DETECTION}
_DETECTOR_FIELDS.update({'classification.offset_tol': 'classify_offset_tol',
                         'classification.theta_tol': 'classify_theta_tol',
                         'classification.theta_dot_tol': 'classify_theta_dot_tol'})


@dataclass(frozen=True)
class ClassifierConfig:
    """Frozen configuration of the classifier."""

    shared: SharedConfig
    detector: DetectorConfig


def classifier_config_from(values) -> ClassifierConfig:
    """Build the :class:`ClassifierConfig`; raise ParameterRejected naming the parameter."""
    shared = shared_config_from(values)
    try:
        detector = DetectorConfig(**{field: float(values[param])
                                     for param, field in _DETECTOR_FIELDS.items()})
    except ValueError as exc:
        text = str(exc)
        for param, field in sorted(_DETECTOR_FIELDS.items(), key=lambda i: -len(i[1])):
            text = text.replace(f'DetectorConfig.{field}', param)
        raise ParameterRejected(text) from exc
    return ClassifierConfig(shared=shared, detector=detector)


class DisturbanceClassifier(ManagedNode):
    """
    The disturbance classifier node.

    Parameters
    ----------
    standalone : bool
        True: subscribe the sensors itself, with a lifecycle of its own
        (:mod:`hip_reflex.nodes.managed`; it detects and publishes only while
        active); False: driven by ``reflex_node``.
    **kwargs
        Passed to ``rclpy.lifecycle.LifecycleNode``.

    """

    def __init__(self, standalone: bool = True, **kwargs):
        super().__init__('disturbance_classifier', managed_alone=standalone, **kwargs)
        self.diagnostics = diag.DiagnosticsReporter(self)
        self.parameters = ValidatedParameters(self, CLASSIFIER_SPECS, classifier_config_from,
                                              self._on_config)
        self._detector = self._make_detector(self.config)
        self._state_pub = self.create_publisher(Float64MultiArray, '~/state', 10)
        self._state_msg = LabelledArray(STATE_LABELS)
        self._disturbance_pub = self.create_publisher(
            Float64MultiArray, '~/disturbance',
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self._last_tick = None
        self._com_offset = _no_offset
        self.last_report: Optional[DisturbanceReport] = None
        self.diagnostics.set_level(diag.OK, 'armed: no push')
        self.sensor_input = None
        if standalone:
            self.sensor_input = SensorInput(
                self, make_estimator(self.config.shared), lambda: self.config.shared.tick,
                self.diagnostics, self._standalone_tick, self.on_stale, self.on_resume)
        self.autostart()

    @property
    def config(self) -> ClassifierConfig:
        """Return the current frozen configuration."""
        return self.parameters.config

    def _on_config(self, config: ClassifierConfig) -> None:
        self._detector = self._make_detector(config)
        if self.sensor_input is not None:
            self.sensor_input.set_estimator(make_estimator(config.shared))
            self.sensor_input.restart_watchdog()

    def link_com_offset(self, source) -> None:
        """
        Detect on the CoM corrected by ``source(estimate) -> float`` [m].

        ``reflex_node`` links the Commander's payload estimate.

        Unlinked (standalone): on the estimated CoM; the generator corrects the report.
        """
        self._com_offset = source

    def disturbance_subscribers(self) -> int:
        """Return how many subscriptions ``~/disturbance`` is matched with."""
        return self._disturbance_pub.get_subscription_count()

    @staticmethod
    def _make_detector(config: ClassifierConfig) -> PushDetector:
        return PushDetector(config.shared.lipfm, config.detector)

    # ------------------------------------------------------------------ control path
    def step(self, tick) -> Optional[DisturbanceReport]:
        """Run the detector on this tick; return the report of a new push, else None."""
        config = self.config
        est = tick.estimate
        offset = self._com_offset(est)
        s_now = config.shared.lipfm.omega * (est.x + offset) + est.x_dot  # S [m/s]
        self._last_tick = (tick, s_now)
        was_armed = self._detector.armed
        try:
            event = self._detector.update(tick.estimate, offset)
        except ValueError as exc:  # non-finite estimate: never used
            self.diagnostics.count('detector_rejected')
            self.get_logger().warning(f'detector: {exc}', throttle_duration_sec=5.0)
            return None
        if event is None:
            if self._detector.armed and not was_armed:  # recovered: re-armed
                self.diagnostics.set_level(diag.OK, 'recovered: armed')
            return None
        kind = event.kind or 'UTB'
        report = DisturbanceReport(stamp=event.stamp, state=event.initial, s0=event.s0,
                                   case=event.case, kind=kind, sign=event.sign,
                                   recoverable=event.recoverable, margin=event.margin)
        self.last_report = report
        self._disturbance_pub.publish(report.to_msg())
        self.diagnostics.count('pushes_detected')
        self.diagnostics.update(last_s0=report.s0, case=report.case, kind=report.kind,
                                sign=report.sign, margin=report.margin,
                                recoverable=report.recoverable)
        if not report.recoverable:
            self.diagnostics.set_level(diag.ERROR, f'unrecoverable push (|S0| >= Phi, margin '
                                       f'{report.margin:.3f}): step required')
        elif report.margin < config.shared.margin_warn:
            self.diagnostics.set_level(diag.WARN, f'push case {report.case} ({kind}), small '
                                       f'margin {report.margin:.3f}')
        else:
            self.diagnostics.set_level(diag.OK, f'push case {report.case} ({kind}), margin '
                                       f'{report.margin:.3f}')
        return report

    def finish_tick(self) -> None:
        """
        Publish the tick's estimated state (after the command is out), if anyone listens.

        A publish costs ~25 us even with no subscriber (Fast DDS, measured in
        docs/benchmarks.md), 2.5 % of a core at 1 kHz: skipped when unheard.
        """
        if self._last_tick is not None and self._state_pub.get_subscription_count():
            tick, s_now = self._last_tick
            self._state_pub.publish(state_to_msg(tick.stamp, tick.estimate, s_now,
                                                 self._state_msg))
            self._last_tick = None

    def on_stale(self, silent: float) -> None:
        """Sensors silent: report STALE."""
        self.diagnostics.update(sensor_silence_s=silent)
        self.diagnostics.set_level(diag.STALE, 'sensors stale')

    def on_resume(self) -> None:
        """Sensors back."""
        self.diagnostics.set_level(diag.OK, 'sensors back: armed')

    def _standalone_tick(self, tick) -> None:
        if not self._active:
            self.diagnostics.count('ticks_inactive')
            return
        self.step(tick)
        self.finish_tick()


def main(args=None):
    """Run ``disturbance_classifier`` standalone."""
    from hip_reflex.nodes.runner import run_nodes
    return run_nodes(args, lambda: [DisturbanceClassifier(standalone=True)])
