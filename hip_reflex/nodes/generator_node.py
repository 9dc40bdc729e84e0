"""
``primitive_generator``: the push reflex, through ``hip_reflex.control.commander.Commander``.

The node holds a :class:`~hip_reflex.control.commander.Commander` (the single-commander
state machine of the no-ROS runner ``hip_reflex.eval.evaluation``) and ticks it on
every sensor tick with the tick's estimate and, when the classifier reported a
push (in-process in ``reflex_node``; standalone, ``/disturbance_classifier/
disturbance`` as it arrives), the push.  It commands the tick (hips
``-tau/2`` each, knees from the virtual-leg height hold) exactly when the
Commander's mode is ``PRIMITIVE`` or ``UNRECOVERABLE``; otherwise the LQR
commands.  The ``controller`` parameter (:data:`hip_reflex.control.replanner.CONTROLLERS`):

``closed_loop`` (default), ``tracking``, ``replan``
    The closed-loop follower runs every tick from the tick's estimate
    (tracking with residual stages and pitch guard; ``replan``: re-planning)
    until its state-based hand-over (``closed_loop.handover_*``); then the
    Commander's LQR commands, on the deviation from the stable orbit (the
    orbit tail); ``|S| > closed_loop.reenter_s``
    re-plans (at most twice per push, the Commander's rule).
``open_loop``
    The paper: the primitive planned from the frozen state at the push
    (budget ``torque_headroom tau_max``, limits ``theta_max``, ``mu``), played
    as the mean torque over each tick, hand-over at ``T``.
``pratt``
    Pratt's single bang (Eq. 9), open loop, then the LQR.
``lqr``
    No primitive: the LQR alone (pushes are still detected and reported).
    ``enabled: false`` is the same whatever ``controller`` says.

Online identification (``adaptation.*``, :mod:`hip_reflex.estimation.adaptation`): the
Commander fits the LIPFM torque gains ``a = 1/(m z0)`` and ``c = 1/J`` from the
response to its own commands, re-designs the LQR (the LQR node's ``q``, ``r``)
for them, plans the next primitive with them, and plans no primitive (the LQR
alone, WARN) while they are off the configured ``lipfm.*`` model by more than
``adaptation.model_tolerance``; the first push after start is answered by the
LQR until its response has been identified (``adaptation.cold_wait`` at most).
The identifier survives Commander rebuilds and is reset when ``lipfm.*`` or an
``adaptation.*`` setting changes.  In ``reflex_node`` the LQR commands with the
re-designed gain too; the standalone ``lqr_fallback`` keeps its configured gain,
so standalone the identification is off.

``controller`` and the other settings may be changed at any time; a change
takes effect between pushes (the new Commander is built when the running one
is back to STANDING), never in the middle of a primitive.

On every new primitive (the push's, a residual stage, a re-plan) the plan is
published on ``~/plan`` and ``~/active`` = true; ``~/active`` = false when the
generator stops commanding.

Unrecoverable push (``|S0| >= Phi`` or no admissible primitive): the
Commander's best effort, the saturated single bang ``tau = sgn(S) tau_max``
towards capture from the current S, until ``|S| < unrecoverable_exit_s`` or
for at most ``best_effort_duration``; an ERROR diagnostic 'step required'
while it runs (WARN 'the last push required a step' after it).
"""

from dataclasses import dataclass, replace
import time
from typing import Optional

from hip_reflex.control.commander import Commander, CommanderConfig, Mode
from hip_reflex.control.control_defaults import lqr_gain, TUNED_Q, TUNED_R
from hip_reflex.control.replanner import ClosedLoopConfig, CONTROLLERS
from hip_reflex.estimation.adaptation import AdaptationConfig, TorqueGainIdentifier
from hip_reflex.estimation.detector import DisturbanceEvent
from hip_reflex.model.virtual_leg import joint_efforts
from hip_reflex.nodes import diagnostics as diag
from hip_reflex.nodes.commands import CommandOutput
from hip_reflex.nodes.conversions import duration_to_msg, make_estimator, stamp_to_msg
from hip_reflex.nodes.params import ParameterRejected, ParamSpec, ValidatedParameters
from hip_reflex.nodes.report import DisturbanceReport
from hip_reflex.nodes.sensor_input import SensorInput
from hip_reflex.nodes.shared import shared_config_from, SHARED_SPECS, SharedConfig
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

_COMMANDING = (Mode.PRIMITIVE, Mode.UNRECOVERABLE)
_DEFAULT_CLOSED = ClosedLoopConfig()
_DEFAULT_ADAPTATION = AdaptationConfig()

GENERATOR_SPECS = SHARED_SPECS + (
    ParamSpec('controller', 'closed_loop', 'Who follows a push: ' + ', '.join(CONTROLLERS)
              + ' (closed_loop: the closed-loop reflex; open_loop: the paper primitive; '
              'pratt: single bang; lqr: no primitive); takes effect between pushes', '-'),
    ParamSpec('enabled', True, 'Plan and stream primitives; false: the LQR alone commands '
              '(pushes are still detected and reported), the same as controller lqr', '-'),
    ParamSpec('torque_headroom', 0.85, 'Fraction kappa of tau_max the primitives are '
              'planned with (the rest is feedback headroom)', '-', 0.05, 1.0),
    ParamSpec('theta_max', 1.25, 'Trunk pitch limit of the planner; 0: not checked',
              'rad', 0.0, 3.14),
    ParamSpec('mu', 0.8, 'Friction coefficient checked by the planner; 0: not checked',
              '-', 0.0, 10.0),
    ParamSpec('closed_loop.handover_s', _DEFAULT_CLOSED.handover_s, 'Hand-over box: |S| '
              'below which the follower hands over to the LQR', 'm/s', 1.0e-4, 1.0),
    ParamSpec('closed_loop.handover_theta', _DEFAULT_CLOSED.handover_theta, 'Hand-over '
              'box: |theta|', 'rad', 1.0e-4, 1.0),
    ParamSpec('closed_loop.handover_theta_dot', _DEFAULT_CLOSED.handover_theta_dot,
              'Hand-over box: |theta_dot|', 'rad/s', 1.0e-4, 10.0),
    ParamSpec('closed_loop.reenter_s', _DEFAULT_CLOSED.reenter_s, 'After a hand-over, |S| '
              'beyond which the follower re-plans (> closed_loop.handover_s)', 'm/s',
              1.0e-4, 10.0),
    ParamSpec('closed_loop.switch_advance', _DEFAULT_CLOSED.switch_advance, 'Switching '
              'times advanced by this: the effective actuator (SEA) delay', 's', 0.0, 0.1),
    ParamSpec('closed_loop.stage_duration', _DEFAULT_CLOSED.stage_duration, 'Target '
              'duration of a residual stage', 's', 0.01, 5.0),
    ParamSpec('closed_loop.max_stages', _DEFAULT_CLOSED.max_stages, 'Primitives per push '
              '(the first plus residual stages), then the LQR', '-', 1, 100),
    ParamSpec('closed_loop.pitch_guard', _DEFAULT_CLOSED.pitch_guard, 'Brake fully when '
              'the trunk would stop beyond this pitch; 0: off', 'rad', 0.0, 3.14),
    ParamSpec('closed_loop.orbit_tail', _DEFAULT_CLOSED.orbit_tail, 'After a hand-over the '
              'LQR acts on the deviation from the stable orbit (composed reflex_node only)',
              '-'),
    ParamSpec('adaptation.enabled', True, 'Identify the torque gains online (reflex_node): '
              're-design the LQR and plan with them, no primitive while they are off the '
              'lipfm model; standalone nodes: off', '-'),
    ParamSpec('adaptation.model_tolerance', _DEFAULT_ADAPTATION.model_tolerance, 'Largest '
              'relative error of the identified gains for which primitives are planned',
              '-', 1.0e-3, 1.0),
    ParamSpec('adaptation.lag', _DEFAULT_ADAPTATION.lag, 'Delay from hip command to its '
              'effect in the estimate (actuator plus sensing), at most 0.015 s', 's',
              0.0, _DEFAULT_ADAPTATION.settle),
    ParamSpec('adaptation.forget_time', _DEFAULT_ADAPTATION.forget_time, 'Time constant of '
              'the forgetting of the identification', 's', 1.0, 1.0e6),
    ParamSpec('adaptation.cold_wait', _DEFAULT_ADAPTATION.cold_wait, 'First push after '
              'start: longest LQR-only wait for its response to be identified; 0: none', 's',
              0.0, 1.0),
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
    """
    Frozen configuration of the generator.

    Attributes
    ----------
    shared : SharedConfig
    controller : str
        Effective controller (``'lqr'`` when ``enabled`` is false).
    enabled : bool
    best_effort_duration : float
        [s]
    commander : CommanderConfig
        Everything but the LQR gain, which comes from the LQR node (composed)
        or is the tuned gain on ``shared.lipfm`` (standalone).

    """

    shared: SharedConfig
    controller: str
    enabled: bool
    best_effort_duration: float  # [s]
    commander: CommanderConfig

    @property
    def unrecoverable_exit_s(self) -> float:
        """Return ``|S|`` [m/s] below which the best effort ends."""
        return self.commander.unrecoverable_exit_s

    @property
    def plan_params(self):
        """Return the LIPFM the primitives are planned with (``tau_max`` times the headroom)."""
        lipfm = self.shared.lipfm
        return type(lipfm)(mass=lipfm.mass, com_height=lipfm.com_height, inertia=lipfm.inertia,
                           tau_max=lipfm.tau_max * self.commander.torque_headroom,
                           gravity=lipfm.gravity)


def generator_config_from(values) -> GeneratorConfig:
    """Build the :class:`GeneratorConfig`; raise ParameterRejected naming the parameter."""
    shared = shared_config_from(values)
    controller = values['controller']
    if controller not in CONTROLLERS:
        raise ParameterRejected(f'controller must be one of {list(CONTROLLERS)}, '
                                f'got {controller!r}')
    enabled = bool(values['enabled'])
    if values['closed_loop.reenter_s'] <= values['closed_loop.handover_s']:
        raise ParameterRejected(
            f'closed_loop.reenter_s ({values["closed_loop.reenter_s"]}) must be > '
            f'closed_loop.handover_s ({values["closed_loop.handover_s"]})')
    try:
        closed = ClosedLoopConfig(
            handover_s=float(values['closed_loop.handover_s']),
            handover_theta=float(values['closed_loop.handover_theta']),
            handover_theta_dot=float(values['closed_loop.handover_theta_dot']),
            reenter_s=float(values['closed_loop.reenter_s']),
            switch_advance=float(values['closed_loop.switch_advance']),
            stage_duration=float(values['closed_loop.stage_duration']),
            max_stages=int(values['closed_loop.max_stages']),
            pitch_guard=float(values['closed_loop.pitch_guard']),
            orbit_tail=bool(values['closed_loop.orbit_tail']))
        cold_wait = float(values['adaptation.cold_wait'])
        adaptation = AdaptationConfig(
            enabled=bool(values['adaptation.enabled']),
            model_tolerance=float(values['adaptation.model_tolerance']),
            lag=float(values['adaptation.lag']),
            forget_time=float(values['adaptation.forget_time']),
            cold_wait=cold_wait if cold_wait > 0.0 else _DEFAULT_ADAPTATION.cold_wait,
            cold_samples=_DEFAULT_ADAPTATION.cold_samples if cold_wait > 0.0 else 0)
        commander = CommanderConfig(
            lqr_gain=lqr_gain(shared.lipfm, TUNED_Q, TUNED_R),
            control_period=1.0 / shared.tick.control_rate,
            sensor_timeout=shared.tick.sensor_timeout,
            torque_headroom=float(values['torque_headroom']),
            theta_max=float(values['theta_max']) or None, mu=float(values['mu']) or None,
            unrecoverable_exit_s=float(values['unrecoverable_exit_s']),
            height_gains=shared.height_gains,
            controller=controller if enabled else 'lqr', closed_loop=closed,
            adaptation=adaptation, lqr_weights=(TUNED_Q, TUNED_R))
    except ValueError as exc:
        raise ParameterRejected(f'closed_loop / commander settings: {exc}') from exc
    return GeneratorConfig(shared=shared, controller=commander.controller, enabled=enabled,
                           best_effort_duration=float(values['best_effort_duration']),
                           commander=commander)


def event_from_report(report: DisturbanceReport) -> DisturbanceEvent:
    """
    Return the Commander's :class:`DisturbanceEvent` for a classifier report.

    Adapter: the report carries what ``Commander`` reads (stamp, frozen LIPFM
    state, S0, case, recoverable); the full estimate and Table 1 result are not
    on the wire, so ``state`` and ``classification`` are None.
    """
    return DisturbanceEvent(stamp=report.stamp, state=None, initial=report.state,
                            s0=report.s0, case=report.case, kind=report.kind,
                            sign=report.sign, recoverable=report.recoverable,
                            margin=report.margin, trigger='report', classification=None)


class PrimitiveGenerator(Node):
    """
    The primitive generator node.

    Parameters
    ----------
    standalone : bool
        True: subscribe the sensors and the disturbance topic itself; False:
        driven by ``reflex_node`` through :meth:`step`.
    lqr_gain : callable, optional
        ``lqr_gain() -> K`` of the LQR node (composed mode: the follower's
        feedback and the Commander's tail use the LQR node's K); default: the
        tuned gain on the node's LIPFM.  Standalone the online identification
        is off (the standalone LQR node could not follow its gain).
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
        self._lqr_source = None  # () -> the LQR node's LqrConfig (gain K, weights q, r)
        self._standalone = standalone
        self._identifier = None
        self._identifier_key = None
        self._reported_windows = 0
        self._trusted = True
        self._commander = None
        self._commander_key = None
        self._built_from = (None, None)  # (config, LQR config) the Commander is up to date with
        self._commanding = False
        self._unrecoverable_since = None  # [s]
        self._last_command = None  # the Commander's Command of the last tick
        self._last_primitive = None
        self._pending_report = None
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

    @property
    def mode(self) -> Mode:
        """Return the Commander's mode of the last tick."""
        return Mode.STANDING if self._commander is None else self._commander.mode

    def link_lqr(self, lqr_config) -> None:
        """
        Use the LQR node's gain and weights from the next Commander on.

        ``lqr_config() -> LqrConfig``: its ``gain`` K, and its weights ``q``,
        ``r``, with which the Commander re-designs the gain for the identified
        model (unlinked: the tuned ones of ``commander.*``).
        """
        self._lqr_source = lqr_config

    def adapted_gain(self):
        """Return the LQR gain re-designed for the identified model, or None (not adapting)."""
        commander = self._commander
        if commander is None or commander.identifier is None or \
                commander.identifier.samples == 0:
            return None
        return commander.gain

    @property
    def identifier(self):
        """Return the online torque-gain estimator (None: off)."""
        return self._identifier

    def _on_config(self, config: GeneratorConfig) -> None:
        if self.sensor_input is not None:
            self.sensor_input.set_estimator(make_estimator(config.shared.model))
            self.sensor_input.restart_watchdog()

    # ------------------------------------------------------------------ Commander
    def _commander_for_tick(self) -> Commander:
        """Return the Commander; rebuild it (between pushes only) if the settings changed."""
        config = self.config
        lqr = None if self._lqr_source is None else self._lqr_source()
        if self._commander is not None and self._built_from[0] is config \
                and self._built_from[1] is lqr:
            return self._commander  # nothing changed (frozen configs: identity suffices)
        gain, weights = config.commander.lqr_gain, config.commander.lqr_weights
        if lqr is not None:
            gain, weights = tuple(lqr.gain), (tuple(lqr.q), lqr.r)
        adaptation = config.commander.adaptation
        if self._standalone and adaptation.enabled:
            adaptation = replace(adaptation, enabled=False)
        key = (config.shared.lipfm, adaptation)
        if key != self._identifier_key:  # a new model or settings: identify afresh
            self._identifier_key = key
            self._identifier = TorqueGainIdentifier(config.shared.lipfm, adaptation) \
                if adaptation.enabled else None
            self._reported_windows = 0
        changed = self._commander_key is None or config is not self._commander_key[0] \
            or (gain, weights, self._identifier) != self._commander_key[1:]
        if self._commander is None or (changed and self._commander.mode not in _COMMANDING):
            cfg = CommanderConfig(**{**config.commander.__dict__, 'lqr_gain': gain,
                                     'lqr_weights': weights, 'adaptation': adaptation})
            self._commander = Commander(config.shared.model, cfg, config.shared.lipfm,
                                        identifier=self._identifier)
            self._commander_key = (config, gain, weights, self._identifier)
            changed = False
        if not changed:  # else a push is running: check again next tick
            self._built_from = (config, lqr)
        return self._commander

    def _report_identification(self, commander) -> None:
        """Diagnostics of the online identification (when a window was fitted)."""
        ident = commander.identifier
        if ident is None or ident.samples == self._reported_windows:
            return
        self._reported_windows = ident.samples
        ratio_a, ratio_c, ratio_w = ident.ratios
        sigma_a, sigma_c = ident.standard_errors
        params = commander.params
        self.diagnostics.update(identified_windows=ident.samples,
                                identified_torque_gain_ratio=ratio_a,
                                identified_torque_gain_ratio_sigma=sigma_a,
                                identified_pitch_gain_ratio=ratio_c,
                                identified_pitch_gain_ratio_sigma=sigma_c,
                                identified_omega2_ratio=ratio_w,
                                identified_mass_kg=params.mass,
                                identified_inertia_kg_m2=params.inertia,
                                identified_model_trusted=commander.model_trusted,
                                **{f'identified_K{i}': k for i, k in enumerate(commander.gain)})
        if commander.model_trusted != self._trusted:
            self._trusted = commander.model_trusted
            if self._trusted:
                self.get_logger().info('identified torque gains back within '
                                       'adaptation.model_tolerance: primitives enabled')
                if self.diagnostics.level == diag.WARN:
                    self.diagnostics.set_level(diag.OK, 'standing: model within tolerance')
            else:
                why = (f'identified torque gains off the lipfm model (a x{ratio_a:.3f}, '
                       f'c x{ratio_c:.3f}): primitives disabled, LQR only; re-identify '
                       'the robot and set lipfm.*')
                self.get_logger().warning(why)
                self.diagnostics.count('model_gate_closed')
                self.diagnostics.set_level(diag.WARN, why)

    def is_active(self, stamp: float) -> bool:
        """Return whether the generator commands the tick at ``stamp`` (after :meth:`step`)."""
        return self._commanding

    def last_command(self):
        """
        Return the Commander's :class:`~hip_reflex.control.commander.Command` of the last tick.

        In ``reflex_node`` the LQR node publishes it when no primitive covers
        the tick (one control path).
        """
        return self._last_command

    def step(self, tick, report: Optional[DisturbanceReport] = None) -> bool:
        """
        Tick the Commander (with the push, if any); command if it is in a primitive mode.

        Returns
        -------
        bool
            True if this node sent the tick's effort command.

        """
        if report is None:
            report, self._pending_report = self._pending_report, None
        commander = self._commander_for_tick()
        event = None
        started = time.perf_counter()
        if report is not None and self.config.controller != 'lqr':
            event = event_from_report(report)
        cmd = commander.tick(tick.stamp, tick.estimate, event)
        if event is not None:
            self._report_plan(report, cmd, (time.perf_counter() - started) * 1e6)
        self._report_identification(commander)
        est = tick.estimate
        if cmd.mode is Mode.UNRECOVERABLE:
            if self._unrecoverable_since is None or event is not None:
                self._unrecoverable_since = tick.stamp
            if tick.stamp - self._unrecoverable_since >= self.config.best_effort_duration:
                commander.reset()  # best effort over: the Commander's LQR from here
                cmd = commander.tick(tick.stamp, tick.estimate)
        else:
            self._unrecoverable_since = None
        self._last_command = cmd
        if cmd.mode not in _COMMANDING:
            if self._commanding:
                self._finish()
            return False
        self._publish_new_plan(cmd, est)
        self.command.publish(cmd.efforts, self.config.shared.model)  # the Commander's
        return True

    def _publish_new_plan(self, cmd, est) -> None:
        """Publish ``~/plan`` if the command follows a new primitive; ``~/active`` = true."""
        primitive = cmd.primitive
        start = cmd.primitive_start if cmd.primitive_start is not None else cmd.stamp
        key = None if primitive is None else (start, primitive.kind, primitive.sign,
                                              round(primitive.T, 9), round(primitive.a, 9),
                                              round(primitive.b, 9))
        if key is not None and key != self._last_primitive:
            # A new plan (push, residual stage, re-track, re-plan): published once.
            self._last_primitive = key
            self._plan_pub.publish(self._trajectory(
                start, est.theta, est.x, [0.0] + [float(t) for t in primitive.switch_times()],
                primitive))
        if not self._commanding:
            self._commanding = True
            self._publish_active(True)

    def finish_tick(self) -> None:
        """Work after the command is out (nothing yet: plans are published when made)."""

    def cancel(self, why: str) -> None:
        """Drop the running primitive (used when the sensors go stale)."""
        if self._commander is not None and (self._commanding
                                            or self._commander.mode in _COMMANDING):
            self.get_logger().warning(f'primitive cancelled: {why}')
            self._commander.reset()
        if self._commanding:
            self._finish()

    def on_stale(self, silent: float) -> None:
        """Sensors silent: cancel, report STALE (the LQR sends the safe command)."""
        self.cancel('sensors stale')
        self.diagnostics.update(sensor_silence_s=silent)
        self.diagnostics.set_level(diag.STALE, 'sensors stale: primitive cancelled')

    # ------------------------------------------------------------------ diagnostics
    def _report_plan(self, report: DisturbanceReport, cmd, solve_us: float) -> None:
        """Diagnostics of a push the Commander just planned (or found unrecoverable)."""
        if cmd.mode is Mode.UNRECOVERABLE:
            duration = self.config.best_effort_duration
            self.diagnostics.update(last_s0=report.s0, case=report.case, kind='BEST_EFFORT',
                                    T=duration, a=1.0, b=1.0, solve_time_us=solve_us,
                                    margin=report.margin, reason=cmd.reason)
            self.diagnostics.count('unrecoverable_pushes')
            self.diagnostics.set_level(diag.ERROR, f'step required: {cmd.reason}')
            self.get_logger().error(f'unrecoverable push, step required: {cmd.reason}')
            sign = 1 if report.s0 >= 0.0 else -1
            tau = sign * self.config.shared.lipfm.tau_max
            self._plan_pub.publish(self._trajectory(report.stamp, report.state.theta,
                                                    report.state.x, [0.0, duration],
                                                    None, [tau, 0.0]))
            self._last_primitive = None
            return
        primitive = cmd.primitive
        if primitive is None:
            return
        self.diagnostics.update(last_s0=report.s0, case=report.case, kind=primitive.kind,
                                T=primitive.T, a=primitive.a, b=primitive.b,
                                solve_time_us=solve_us, margin=report.margin, reason='')
        self.diagnostics.count('primitives_planned')
        what = f'{self.config.controller}: {primitive.kind}'
        if report.margin < self.config.shared.margin_warn:
            self.diagnostics.set_level(diag.WARN, f'{what} running, small margin '
                                       f'{report.margin:.3f}')
        else:
            self.diagnostics.set_level(diag.OK, f'{what} running')

    def _finish(self) -> None:
        self._commanding = False
        self._last_primitive = None
        self._publish_active(False)
        if self.diagnostics.level == diag.ERROR:
            # The best effort is over: keep it visible, but the robot is under the LQR.
            self.diagnostics.set_level(diag.WARN, 'best effort done; the last push required '
                                       'a step')
        elif self.diagnostics.level != diag.STALE:
            self.diagnostics.set_level(diag.OK, 'standing: no primitive')

    # ------------------------------------------------------------------ outputs
    def _publish_active(self, active: bool) -> None:
        self._active_pub.publish(Bool(data=bool(active)))

    def _trajectory(self, stamp: float, theta: float, x: float, times, primitive,
                    torques=None) -> JointTrajectory:
        """Hip and knee efforts from each switching time on (knee: see _planned_efforts)."""
        config = self.config.shared
        model = config.model
        if torques is None:
            torques = [float(primitive.torque(t)) for t in times]
        msg = JointTrajectory()
        msg.header.stamp = stamp_to_msg(stamp)
        msg.joint_names = list(model.joint_names)
        for t, tau in zip(times, torques):
            point = JointTrajectoryPoint()
            point.effort = list(_planned_efforts(model, theta, x, config, tau))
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
        state = None if self.sensor_input is None else self.sensor_input.estimator.state
        if state is None or self.config.controller == 'lqr':
            self._pending_report = report  # planned in the next tick
            return
        # Plan at once from the report's frozen state (published now, commanded from
        # the next tick on): the Commander ticks at the report's stamp on the last estimate.
        commander = self._commander_for_tick()
        started = time.perf_counter()
        cmd = commander.tick(max(report.stamp, state.stamp), state, event_from_report(report))
        self._report_plan(report, cmd, (time.perf_counter() - started) * 1e6)
        if cmd.mode in _COMMANDING:
            if cmd.mode is Mode.UNRECOVERABLE:
                self._unrecoverable_since = report.stamp
            self._publish_new_plan(cmd, state)


def _planned_efforts(model, theta: float, x: float, config, tau: float):
    """
    Planned joint efforts for hip torque ``tau``.

    The knee effort is feedback on the measured height in the control path;
    in the plan it is the height-hold effort for ``tau`` at the frozen initial
    state, with the legs in the standing pose for that trunk pitch and the CoM
    at z0 (what the hold aims for).
    """
    from hip_reflex.model.leg_kinematics import standing_pose
    q_hip, q_knee = standing_pose(model, pitch=theta)
    return joint_efforts(model, tau, theta, q_hip, q_knee, x, model.com_height, 0.0,
                         gains=config.height_gains)


def main(args=None):
    """Run ``primitive_generator`` standalone."""
    from hip_reflex.nodes.runner import run_nodes
    return run_nodes(args, lambda: [PrimitiveGenerator(standalone=True)])
