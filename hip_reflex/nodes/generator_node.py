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

import time
from typing import Optional

from hip_reflex.control.best_effort import BestEffortLimit
from hip_reflex.control.command import COMMANDING as _COMMANDING
from hip_reflex.control.commander import Commander, Mode
from hip_reflex.control.commander_keeper import CommanderKeeper
from hip_reflex.control.efforts import safe_efforts
from hip_reflex.estimation.detector import DisturbanceEvent
from hip_reflex.model.lipfm import LipfmState
from hip_reflex.nodes import diagnostics as diag
from hip_reflex.nodes.commands import CommandOutput
from hip_reflex.nodes.conversions import make_estimator
from hip_reflex.nodes.generator_config import (generator_config_from, GENERATOR_SPECS,
                                               GeneratorConfig)
from hip_reflex.nodes.generator_report import GeneratorReport, LATCHED_QOS
from hip_reflex.nodes.managed import ManagedNode
from hip_reflex.nodes.params import ValidatedParameters
from hip_reflex.nodes.report import DisturbanceReport
from hip_reflex.nodes.sensor_input import SensorInput
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

__all__ = ['event_from_report', 'GENERATOR_SPECS', 'GeneratorConfig', 'generator_config_from',
           'LATCHED_QOS', 'main', 'PrimitiveGenerator']


def event_from_report(report: DisturbanceReport, com_offset: float = 0.0,
                      omega: float = 0.0) -> DisturbanceEvent:
    """
    Return the Commander's :class:`DisturbanceEvent` for a classifier report.

    Adapter: the report carries what ``Commander`` reads (stamp, frozen LIPFM
    state, S0, case, recoverable); the full estimate and Table 1 result are not
    on the wire, so ``state`` and ``classification`` are None.  A report of the
    standalone classifier is about the estimated CoM; ``com_offset`` [m] (the
    Commander's payload estimate) moves its ``x`` and ``S0 = omega x + x_dot``
    (``omega`` [1/s]) to the CoM the Commander feeds back.
    """
    initial, s0 = report.state, report.s0
    if com_offset != 0.0:
        initial = LipfmState(initial.x + com_offset, initial.x_dot, initial.theta,
                             initial.theta_dot)
        s0 = omega * initial.x + initial.x_dot
    return DisturbanceEvent(stamp=report.stamp, state=None, initial=initial,
                            s0=s0, case=report.case, kind=report.kind,
                            sign=report.sign, recoverable=report.recoverable,
                            margin=report.margin, trigger='report', classification=None)


class PrimitiveGenerator(ManagedNode):
    """
    The primitive generator node.

    Parameters
    ----------
    standalone : bool
        True: subscribe the sensors and the disturbance topic itself, with a
        lifecycle of its own (:mod:`hip_reflex.nodes.managed`); False:
        driven by ``reflex_node`` through :meth:`step` and its transitions.
    lqr_gain : callable, optional
        ``lqr_gain() -> K`` of the LQR node (composed mode: the follower's
        feedback and the Commander's tail use the LQR node's K); default: the
        tuned gain on the node's LIPFM.  Standalone the online identification
        is off (the standalone LQR node could not follow its gain).
    **kwargs
        Passed to ``rclpy.lifecycle.LifecycleNode``.

    """

    def __init__(self, standalone: bool = True, **kwargs):
        super().__init__('primitive_generator', managed_alone=standalone, **kwargs)
        self.diagnostics = diag.DiagnosticsReporter(self)
        self.parameters = ValidatedParameters(self, GENERATOR_SPECS, generator_config_from,
                                              self._on_config)
        self.command = CommandOutput(self, self.diagnostics)
        self.reporter = GeneratorReport(self, self.diagnostics)
        self._lqr_source = None  # () -> the LQR node's LqrConfig (gain K, weights q, r)
        self._keeper = CommanderKeeper(standalone)
        self._best_effort = BestEffortLimit()
        self._last_command = None  # the Commander's Command of the last tick
        self._last_estimate = None  # the estimate of the last tick (for the safe command)
        self._pending_report = None
        self.reporter.publish_active(False)
        self.diagnostics.set_level(diag.OK, 'standing: no primitive')
        self.sensor_input = None
        if standalone:
            config = self.parameters.config.shared
            self.sensor_input = SensorInput(
                self, make_estimator(config), lambda: self.config.shared.tick,
                self.diagnostics, self._standalone_tick, self.on_stale)
            self.create_subscription(Float64MultiArray, 'disturbance_classifier/disturbance',
                                     self._on_disturbance_msg,
                                     QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.autostart()

    @property
    def config(self) -> GeneratorConfig:
        """Return the current frozen configuration."""
        return self.parameters.config

    @property
    def mode(self) -> Mode:
        """Return the Commander's mode of the last tick."""
        return Mode.STANDING if self._commander is None else self._commander.mode

    def com_offset(self, estimate) -> float:
        """Return the Commander's payload CoM offset ``b`` [m] for ``estimate`` (this tick's)."""
        if not self.config.commander.payload.enabled:
            return 0.0
        return self._commander_for_tick().com_offset_for(estimate)

    def _event(self, report, commander, from_topic):
        """
        Return the report's event.

        ``from_topic``: the standalone classifier's, about the estimated CoM, which
        the Commander's payload offset corrects; reflex_node's classifier already did.
        """
        offset = commander.com_offset_for(None) if from_topic else 0.0
        return event_from_report(report, offset, self.config.shared.lipfm.omega)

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
        return self._keeper.identifier

    def _on_config(self, config: GeneratorConfig) -> None:
        if self.sensor_input is not None:
            self.sensor_input.set_estimator(make_estimator(config.shared))
            self.sensor_input.restart_watchdog()

    # ------------------------------------------------------------------ Commander
    @property
    def _commander(self) -> Optional[Commander]:
        """Return the current Commander (None before the first tick)."""
        return self._keeper.commander

    def _commander_for_tick(self) -> Commander:
        """Return the Commander; rebuild it (between pushes only) if the settings changed."""
        config = self.config
        lqr = None if self._lqr_source is None else self._lqr_source()
        return self._keeper.commander_for(config, config.commander, config.shared.model,
                                          config.shared.lipfm, lqr)

    def is_active(self, stamp: float) -> bool:
        """Return whether the generator commands the tick at ``stamp`` (after :meth:`step`)."""
        return self.reporter.active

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
        from_topic = report is None
        if from_topic:
            report, self._pending_report = self._pending_report, None
        commander = self._commander_for_tick()
        event = None
        started = time.perf_counter()
        if report is not None and self.config.controller != 'lqr':
            event = self._event(report, commander, from_topic)
        cmd = commander.tick(tick.stamp, tick.estimate, event)
        self._last_estimate = tick.estimate
        if event is not None:
            self.reporter.plan(self.config, report, cmd, (time.perf_counter() - started) * 1e6)
        self.reporter.identification(commander, self._keeper.identifier_builds)
        if self._best_effort.expired(cmd, tick.stamp, event is not None,
                                     self.config.best_effort_duration):
            commander.reset()  # best effort over: the Commander's LQR from here
            cmd = commander.tick(tick.stamp, tick.estimate)
        self._last_command = cmd
        if cmd.mode not in _COMMANDING:
            if self.reporter.active:
                self.reporter.finish()
            return False
        self.reporter.publish_new_plan(self.config, cmd, tick.estimate)
        self.command.publish(cmd.efforts, self.config.shared.model)  # the Commander's
        return True

    def finish_tick(self) -> None:
        """Work after the command is out (nothing yet: plans are published when made)."""

    def cancel(self, why: str) -> None:
        """Drop the running primitive (used when the sensors go stale)."""
        commander = self._commander
        if commander is not None and self.commanding:
            self.get_logger().warning(f'primitive cancelled: {why}')
            commander.reset()
        if self.reporter.active:
            self.reporter.finish()

    @property
    def commanding(self) -> bool:
        """Return whether this node sent the last tick's command (a primitive or best effort)."""
        commander = self._commander
        return self.reporter.active or (commander is not None and commander.mode in _COMMANDING)

    def send_safe_command(self) -> None:
        """Publish the safe command: hips 0, knees the gravity feed-forward."""
        model = self.config.shared.model
        self.command.publish(safe_efforts(model, self._last_estimate), model)

    # ------------------------------------------------------------------ lifecycle
    def activated(self) -> None:
        """Active: from the LQR holding balance (no primitive carried over)."""
        self.cancel('activated: LQR')
        self.diagnostics.set_level(diag.OK, 'active: standing, no primitive')

    def deactivated(self, why: str) -> None:
        """Inactive: cancel a primitive; the safe command if this node was commanding."""
        was_commanding = self.commanding
        self.cancel(why)
        if was_commanding:
            self.send_safe_command()
        self.diagnostics.set_level(diag.OK, f'inactive ({why}): not commanding')

    def final_command(self) -> None:
        """At process stop: the safe command if this node was commanding (else the LQR's)."""
        if self._active and self.commanding:
            self.send_safe_command()

    def on_stale(self, silent: float) -> None:
        """Sensors silent: cancel, report STALE (the LQR sends the safe command)."""
        self.cancel('sensors stale')
        self.diagnostics.update(sensor_silence_s=silent)
        self.diagnostics.set_level(diag.STALE, 'sensors stale: primitive cancelled')

    def _standalone_tick(self, tick) -> None:
        if not self._active:
            self.diagnostics.count('ticks_inactive')
            return
        if self.diagnostics.level == diag.STALE:
            self.diagnostics.set_level(diag.OK, 'sensors back')
        self.step(tick)

    def _on_disturbance_msg(self, msg: Float64MultiArray) -> None:
        """Standalone: plan at once (published now, commanded from the next tick)."""
        if not self._active:
            self.diagnostics.count('disturbances_inactive')
            return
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
        cmd = commander.tick(max(report.stamp, state.stamp), state,
                             self._event(report, commander, True))
        self.reporter.plan(self.config, report, cmd, (time.perf_counter() - started) * 1e6)
        if cmd.mode in _COMMANDING:
            if cmd.mode is Mode.UNRECOVERABLE:
                self._best_effort.start(report.stamp)
            self.reporter.publish_new_plan(self.config, cmd, state)


def main(args=None):
    """Run ``primitive_generator`` standalone."""
    from hip_reflex.nodes.runner import run_nodes
    return run_nodes(args, lambda: [PrimitiveGenerator(standalone=True)])
