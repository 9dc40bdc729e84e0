"""
``primitive_generator``: plans the hip-torque primitive and streams it.

On a disturbance (in-process from the classifier in ``reflex_node``; when
standalone, on ``/disturbance_classifier/disturbance`` as it arrives) it
solves T, a, b from the frozen
initial state (``hip_reflex.solver.solve_primitive``, kind ``'auto'``),
publishes the plan on ``~/plan`` and ``~/active`` = true, and while the
primitive runs it sends, in every tick, the effort command: hips
``-tau(t)/2`` each, knees from the virtual-leg height hold.  At ``T`` it stops
commanding and publishes ``~/active`` = false; the LQR commands from that
tick on.  A new push during a primitive is planned from its own frozen
state and replaces the running primitive.

Each tick commands the mean primitive torque over ``[t, t + 1/control_rate)``
(``hip_reflex.commander.primitive_average``), so the commanded impulse is the
plan's whatever the phase of the ticks.

Unrecoverable push (``UnrecoverableDisturbance``: ``|S0| >= Phi`` or no
admissible primitive): best effort, the saturated single bang
``tau = sgn(S) tau_max`` towards capture from the current S (the rule of
``hip_reflex.commander``), until ``|S| < unrecoverable_exit_s`` or for at
most ``best_effort_duration``; an ERROR diagnostic 'step required' while it
runs (WARN 'the last push required a step' after it); the node keeps
running.
"""

from dataclasses import dataclass
import math
import time
from typing import Optional

from hip_reflex.commander import primitive_average
from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.nodes import diagnostics as diag
from hip_reflex.nodes.commands import CommandOutput, efforts_for
from hip_reflex.nodes.conversions import duration_to_msg, make_estimator, stamp_to_msg
from hip_reflex.nodes.params import ParamSpec, ValidatedParameters
from hip_reflex.nodes.report import DisturbanceReport
from hip_reflex.nodes.sensor_input import SensorInput
from hip_reflex.nodes.shared import shared_config_from, SHARED_SPECS, SharedConfig
from hip_reflex.solver import solve_primitive
from hip_reflex.virtual_leg import joint_efforts
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

GENERATOR_SPECS = SHARED_SPECS + (
    ParamSpec('enabled', True, 'Plan and stream primitives; false: the LQR alone commands '
              '(pushes are still detected and reported), for comparisons', '-'),
    ParamSpec('best_effort_duration', 0.5, 'Longest saturated single bang '
              'tau = sgn(S) tau_max sent for an unrecoverable push', 's', 0.0, 5.0),
    ParamSpec('unrecoverable_exit_s', 0.01, '|S| below which the best effort hands over '
              'to the LQR (captured)', 'm/s', 1.0e-6, 10.0),
)
#: Latched, reliable: a late subscriber still learns the last plan / activity.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


@dataclass(frozen=True)
class GeneratorConfig:
    """Frozen configuration of the generator."""

    shared: SharedConfig
    enabled: bool
    best_effort_duration: float  # [s]
    unrecoverable_exit_s: float  # [m/s]


def generator_config_from(values) -> GeneratorConfig:
    """Build the :class:`GeneratorConfig` from parameter values."""
    return GeneratorConfig(shared=shared_config_from(values), enabled=bool(values['enabled']),
                           best_effort_duration=float(values['best_effort_duration']),
                           unrecoverable_exit_s=float(values['unrecoverable_exit_s']))


@dataclass(frozen=True)
class ActivePlan:
    """
    A running primitive (or best-effort bang).

    Attributes
    ----------
    start : float
        Stamp at which t = 0 [s].
    primitive : object or None
        ``hip_reflex.primitives.Primitive``; None for the best effort.
    sign : int
        Bang sign of the best effort.
    duration : float
        How long it commands [s].

    """

    start: float
    primitive: object
    sign: int
    duration: float

    def covers(self, stamp: float) -> bool:
        """Return whether ``stamp`` lies in ``[start, start + duration)``."""
        return 0.0 <= stamp - self.start < self.duration


class PrimitiveGenerator(Node):
    """
    The primitive generator node.

    Parameters
    ----------
    standalone : bool
        True: subscribe the sensors and the disturbance topic itself; False:
        driven by ``reflex_node`` through :meth:`step`.
    **kwargs
        Passed to ``rclpy.node.Node``.

    """

    def __init__(self, standalone: bool = True, **kwargs):
        super().__init__('primitive_generator', **kwargs)
        self.diagnostics = diag.DiagnosticsReporter(self)
        self.parameters = ValidatedParameters(self, GENERATOR_SPECS, generator_config_from,
                                              self._on_config)
        self.command = CommandOutput(self, self.diagnostics)
        self._plan_pub = self.create_publisher(JointTrajectory, '~/plan', LATCHED_QOS)
        self._active_pub = self.create_publisher(Bool, '~/active', LATCHED_QOS)
        self.plan: Optional[ActivePlan] = None
        self._publish_active(False)
        self.diagnostics.set_level(diag.OK, 'standing: no primitive')
        self.sensor_input = None
        if standalone:
            config = self.parameters.config.shared
            self.sensor_input = SensorInput(
                self, make_estimator(config.model), lambda: self.config.shared.tick,
                self.diagnostics, self._standalone_tick, self.on_stale)
            self.create_subscription(Float64MultiArray, '/disturbance_classifier/disturbance',
                                     self._on_disturbance_msg,
                                     QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))

    @property
    def config(self) -> GeneratorConfig:
        """Return the current frozen configuration."""
        return self.parameters.config

    def _on_config(self, config: GeneratorConfig) -> None:
        if self.sensor_input is not None:
            self.sensor_input.set_estimator(make_estimator(config.shared.model))
            self.sensor_input.restart_watchdog()

    # ------------------------------------------------------------------ control path
    def is_active(self, stamp: float) -> bool:
        """Return whether a primitive (or best effort) commands the tick at ``stamp``."""
        return self.plan is not None and self.plan.covers(stamp)

    def step(self, tick, report: Optional[DisturbanceReport] = None) -> bool:
        """
        Plan on a new disturbance; command if a primitive covers this tick.

        Returns
        -------
        bool
            True if this node sent the tick's effort command.

        """
        if report is not None and self.config.enabled:
            self._plan(report)
        plan = self.plan
        if plan is None:
            return False
        if not plan.covers(tick.stamp):
            self._finish()
            return False
        elapsed = tick.stamp - plan.start  # [s]
        if plan.primitive is not None:
            # Mean torque over the tick [t, t + dt): the commanded impulse equals the
            # plan's whatever the tick phase (zero after T in the last tick).
            period = 1.0 / self.config.shared.tick.control_rate
            tau = primitive_average(plan.primitive, elapsed, elapsed + period)
        else:
            est = tick.estimate
            s_now = self.config.shared.lipfm.omega * est.x + est.x_dot  # [m/s]
            if abs(s_now) < self.config.unrecoverable_exit_s:  # captured: LQR from here
                self._finish()
                return False
            tau = math.copysign(self.config.shared.lipfm.tau_max, s_now)
        self.command.publish(self._efforts(tick, tau), self.config.shared.model)
        return True

    def finish_tick(self) -> None:
        """Work after the command is out (nothing yet: plans are published when made)."""

    def cancel(self, why: str) -> None:
        """Drop the running primitive (used when the sensors go stale)."""
        if self.plan is not None:
            self.get_logger().warning(f'primitive cancelled: {why}')
            self._finish()

    def on_stale(self, silent: float) -> None:
        """Sensors silent: cancel, report STALE (the LQR sends the safe command)."""
        self.cancel('sensors stale')
        self.diagnostics.update(sensor_silence_s=silent)
        self.diagnostics.set_level(diag.STALE, 'sensors stale: primitive cancelled')

    # ------------------------------------------------------------------ planning
    def _plan(self, report: DisturbanceReport) -> None:
        config = self.config.shared
        started = time.perf_counter()
        try:
            primitive = solve_primitive(report.state, config.lipfm, kind='auto')
        except UnrecoverableDisturbance as exc:
            solve_us = (time.perf_counter() - started) * 1e6
            sign = 1 if report.s0 >= 0.0 else -1
            self.plan = ActivePlan(report.stamp, None, sign,
                                   self.config.best_effort_duration)
            self.diagnostics.update(last_s0=report.s0, case=report.case, kind='BEST_EFFORT',
                                    T=self.config.best_effort_duration, a=1.0, b=1.0,
                                    solve_time_us=solve_us, margin=report.margin,
                                    reason=getattr(exc, 'reason', 'unrecoverable'))
            self.diagnostics.count('unrecoverable_pushes')
            self.diagnostics.set_level(diag.ERROR, f'step required: {exc}')
            self.get_logger().error(f'unrecoverable push, step required: {exc}')
            self._publish_plan_best_effort(report, sign)
            self._publish_active(True)
            return
        solve_us = (time.perf_counter() - started) * 1e6
        self.plan = ActivePlan(report.stamp, primitive, primitive.sign, float(primitive.T))
        self.diagnostics.update(last_s0=report.s0, case=report.case, kind=primitive.kind,
                                T=primitive.T, a=primitive.a, b=primitive.b,
                                solve_time_us=solve_us, margin=report.margin, reason='')
        self.diagnostics.count('primitives_planned')
        if report.margin < config.margin_warn:
            self.diagnostics.set_level(diag.WARN, f'{primitive.kind} running, small margin '
                                       f'{report.margin:.3f}')
        else:
            self.diagnostics.set_level(diag.OK, f'{primitive.kind} running')
        self._publish_plan(report, primitive)
        self._publish_active(True)

    def _finish(self) -> None:
        self.plan = None
        self._publish_active(False)
        if self.diagnostics.level == diag.ERROR:
            # The best effort is over: keep it visible, but the robot is under the LQR.
            self.diagnostics.set_level(diag.WARN, 'best effort done; the last push required '
                                       'a step')
        elif self.diagnostics.level != diag.STALE:
            self.diagnostics.set_level(diag.OK, 'standing: no primitive')

    def _efforts(self, tick, tau: float):
        config = self.config.shared
        return efforts_for(config.model, tau, tick.estimate, config.height_gains)

    # ------------------------------------------------------------------ outputs
    def _publish_active(self, active: bool) -> None:
        self._active_pub.publish(Bool(data=bool(active)))

    def _publish_plan(self, report: DisturbanceReport, primitive) -> None:
        times = [0.0] + [float(t) for t in primitive.switch_times()]
        torques = [float(primitive.torque(t)) for t in times]
        self._plan_pub.publish(self._trajectory(report, times, torques))

    def _publish_plan_best_effort(self, report: DisturbanceReport, sign: int) -> None:
        tau = sign * self.config.shared.lipfm.tau_max
        times = [0.0, self.config.best_effort_duration]
        self._plan_pub.publish(self._trajectory(report, times, [tau, 0.0]))

    def _trajectory(self, report: DisturbanceReport, times, torques) -> JointTrajectory:
        """Hip and knee efforts from each switching time on (knee: see _planned_efforts)."""
        config = self.config.shared
        model = config.model
        msg = JointTrajectory()
        msg.header.stamp = stamp_to_msg(report.stamp)
        msg.joint_names = list(model.joint_names)
        for t, tau in zip(times, torques):
            point = JointTrajectoryPoint()
            point.effort = list(_planned_efforts(model, report, config, tau))
            point.time_from_start = duration_to_msg(t)
            msg.points.append(point)
        return msg

    def _standalone_tick(self, tick) -> None:
        if self.diagnostics.level == diag.STALE:
            self.diagnostics.set_level(diag.OK, 'sensors back')
        self.step(tick)

    def _on_disturbance_msg(self, msg: Float64MultiArray) -> None:
        """Standalone: plan at once (published now, commanded from the next tick)."""
        try:
            report = DisturbanceReport.from_msg(msg)
        except (ValueError, TypeError) as exc:
            self.diagnostics.count('malformed_disturbance')
            self.get_logger().warning(f'dropped a malformed disturbance: {exc}',
                                      throttle_duration_sec=5.0)
            return
        if self.config.enabled:
            self._plan(report)


def _planned_efforts(model, report, config, tau: float):
    """
    Planned joint efforts for hip torque ``tau``.

    The knee effort is feedback on the measured height in the control path;
    in the plan it is the height-hold effort for ``tau`` at the frozen initial
    state, with the legs in the standing pose for that trunk pitch and the CoM
    at z0 (what the hold aims for).
    """
    from hip_reflex.leg_kinematics import standing_pose
    q_hip, q_knee = standing_pose(model, pitch=report.state.theta)
    return joint_efforts(model, tau, report.state.theta, q_hip, q_knee, report.state.x,
                         model.com_height, 0.0, gains=config.height_gains)


def main(args=None):
    """Run ``primitive_generator`` standalone."""
    from hip_reflex.nodes.runner import run_nodes
    return run_nodes(args, lambda: [PrimitiveGenerator(standalone=True)])
