"""
``reflex_node``: classifier, generator and LQR in one process, one executor.

The main entry (``ros2 run hip_reflex reflex_node``).  A fourth node,
``reflex_node``, owns the ONLY sensor subscriptions, the estimator and the
stale watchdog; each ``/joint_states`` tick runs, in this one callback and in
this fixed order::

    report = disturbance_classifier.step(tick)      # push detected in tick k ...
    primitive_generator.step(tick, report)          # ... is planned in tick k,
    lqr_fallback.step(tick)                         # commanded in tick k
    (then the non-critical outputs: ~/state)

A timer of its own, not the tick, publishes what there is to watch on
``markers`` (``visualization_msgs/MarkerArray``: links, CoM, capture point,
push, primitive and phase; :mod:`hip_reflex.nodes.markers`) at
``markers.rate_hz``.

Every tick's torque has one source, the generator's Commander
(``hip_reflex.control.commander.Commander``, the code the no-ROS runner and the sweeps
tick): the generator publishes it while a primitive (or best effort) runs,
the LQR node publishes the same Commander's STANDING command otherwise.  The
LQR asks the generator in-process whether a primitive covers the tick, so
exactly one effort command goes out per tick by construction (the
single-commander rule), with no DDS hop between sensor and command.  The
three nodes keep their own names, parameters, publishers and diagnostics.

Managed (``rclpy.lifecycle``, :mod:`hip_reflex.nodes.managed`):
``reflex_node`` is a lifecycle node and, with ``autostart`` (the default),
brings itself to *active* at start-up; it takes the three stages through
each of its transitions.  Deactivating (``ros2 lifecycle set /reflex_node
deactivate``) cancels a running primitive and stops commanding after one
final safe command (hips 0 N m, knees the gravity feed-forward): the LQR
node's, and the generator's too if it was commanding (two writers share the
command topic and DDS orders per writer only, so both writers' last command
is safe); the estimator keeps running.  Activating again resumes with the
LQR holding balance.  With ``autostart:=false`` nothing is commanded until
``configure`` and ``activate``.
"""

from hip_reflex.nodes import diagnostics as diag
from hip_reflex.nodes.classifier_node import DisturbanceClassifier
from hip_reflex.nodes.conversions import make_estimator
from hip_reflex.nodes.generator_node import PrimitiveGenerator
from hip_reflex.nodes.lqr_node import LqrFallback
from hip_reflex.nodes.managed import AUTOSTART, ManagedNode
from hip_reflex.nodes.markers import MarkerPublisher
from hip_reflex.nodes.params import ValidatedParameters
from hip_reflex.nodes.sensor_input import SensorInput
from hip_reflex.nodes.shared import shared_config_from, SHARED_SPECS

__all__ = ['AUTOSTART', 'main', 'ReflexNode']


class ReflexNode(ManagedNode):
    """
    The composed reflex: owns the sensor path and drives the three nodes.

    Parameters
    ----------
    **kwargs
        Passed to every ``rclpy.node.Node`` (e.g. ``parameter_overrides``).

    """

    def __init__(self, **kwargs):
        super().__init__('reflex_node', **kwargs)
        self.diagnostics = diag.DiagnosticsReporter(self)
        self.parameters = ValidatedParameters(self, SHARED_SPECS, shared_config_from,
                                              self._on_config)
        self.classifier = DisturbanceClassifier(standalone=False, **kwargs)
        self.generator = PrimitiveGenerator(standalone=False, **kwargs)
        self.lqr = LqrFallback(standalone=False, primitive_active=self.generator.is_active,
                               command_source=self.generator.last_command, **kwargs)
        self.generator.link_lqr(lambda: self.lqr.config)
        self.classifier.link_com_offset(self.generator.com_offset)
        self._share_time_source()
        self._relaying = False  # a shared change is being copied to the other nodes
        self._share_the_robot_model()
        self.commands_per_tick_violations = 0
        #: Set to a list (or deque) to record ``(stamp, commander, efforts)`` per tick,
        #: commander ``'primitive'`` or ``'lqr'`` (for tests and tools; None: off).
        self.tick_log = None
        self._ignore_until = None  # [s] ticks stamped at or before are dropped
        self.sensor_input = SensorInput(
            self, make_estimator(self.parameters.config),
            lambda: self.parameters.config.tick, self.diagnostics, self._on_tick,
            self._on_stale, self._on_resume)
        self.markers = MarkerPublisher(
            self, lambda: self.parameters.config, lambda: self.sensor_input.estimator.state,
            self.generator.last_command, lambda: self.classifier.last_report)
        self.diagnostics.set_level(diag.OK, 'unconfigured: not commanding')
        self.autostart()

    # ------------------------------------------------------------------ lifecycle
    def _stages(self):
        return (self.classifier, self.generator, self.lqr)

    def configured(self) -> None:
        """Configure the stages (everything is built and validated at construction)."""
        for stage in self._stages():
            stage.trigger_configure()
        self.diagnostics.set_level(diag.OK, 'inactive: not commanding')

    def activated(self) -> None:
        """Activate the stages: command again, from the LQR holding balance."""
        for stage in self._stages():
            stage.trigger_activate()
        self.diagnostics.set_level(diag.OK, 'active: commanding')
        self.get_logger().info('active: commanding')

    def deactivated(self, why: str) -> None:
        """Deactivate the stages: a primitive cancelled, one final safe command, then none."""
        for stage in self._stages():
            stage.trigger_deactivate()
        self.diagnostics.set_level(diag.OK, f'inactive ({why}): not commanding (one final '
                                   'safe command sent)')
        self.get_logger().info(f'{why}: one final safe command, then no commands')

    def cleaned_up(self) -> None:
        """Clean up the stages."""
        for stage in self._stages():
            stage.trigger_cleanup()
        self.diagnostics.set_level(diag.OK, 'unconfigured: not commanding')

    def _share_time_source(self) -> None:
        """
        Give the three stages this node's clock source: one ``/clock`` subscription.

        With ``use_sim_time`` rclpy subscribes ``/clock`` in Python once per
        node; four subscriptions cost this process about 10 % of a core even
        at 100 Hz (benchmarks/bench_resources.py).  The stages' clocks are
        attached to this node's time source instead, so ``use_sim_time`` of
        ``reflex_node`` decides for all four (the launch file and the YAML set
        it for every node alike).  rclpy has no public accessor of a node's
        time source, hence ``_time_source``.
        """
        source = self._time_source
        for stage in self._stages():
            stage._time_source.detach_node()
            source.attach_clock(stage.get_clock())

    def _share_the_robot_model(self) -> None:
        """
        Keep the shared parameters (robot model, LIPFM, tick, IMU) equal on all four nodes.

        Each node declares them (``ros2 param`` works on any of them); a change
        accepted by one is copied to the other three, so that one change
        reaches every stage.  A copy the other node refuses (it cannot: they
        validate the shared values alike) is logged and counted.
        """
        shared = {spec.name for spec in SHARED_SPECS}
        nodes = self.nodes()

        def relay_from(source):
            def relay(parameters) -> None:
                if self._relaying:
                    return
                changed = [p for p in parameters if p.name in shared]
                if not changed:
                    return
                self._relaying = True
                try:
                    for node in nodes:
                        if node is source:
                            continue
                        for result in node.set_parameters(changed):
                            if not result.successful:
                                self.diagnostics.count('shared_parameter_copy_refused')
                                self.get_logger().error(
                                    f'{node.get_name()} refused the shared change of '
                                    f'{source.get_name()}: {result.reason}')
                finally:
                    self._relaying = False
            return relay

        for node in nodes:
            node.add_post_set_parameters_callback(relay_from(node))

    def nodes(self):
        """Return the four nodes to add to the executor."""
        return [self, self.classifier, self.generator, self.lqr]

    def _on_config(self, config) -> None:
        self.sensor_input.set_estimator(make_estimator(config))
        self.sensor_input.restart_watchdog()

    def ignore_ticks_until(self, stamp) -> None:
        """
        Drop (send no command for) ticks stamped at or before ``stamp`` [s].

        ``math.inf`` pauses the reflex, None resumes.  For tools that reset a
        lockstep simulator: pause, note the last stamp, ignore up to it, reset;
        then no command computed before the reset reaches the reset state.
        """
        self._ignore_until = stamp

    def _on_tick(self, tick) -> None:
        if not self._active:
            self.diagnostics.count('ticks_inactive')
            return
        if self._ignore_until is not None and tick.stamp <= self._ignore_until:
            self.diagnostics.count('ticks_ignored')
            return
        sent_before = self.generator.command.sent + self.lqr.command.sent
        try:
            report = self.classifier.step(tick)
            by_primitive = self.generator.step(tick, report)
            by_lqr = self.lqr.step(tick)
        except ValueError as exc:  # the pure code refused this tick's data: never crash
            self.diagnostics.count('tick_errors')
            self.get_logger().error(f'tick at {tick.stamp:.4f} s failed: {exc}; safe command',
                                    throttle_duration_sec=5.0)
            self.generator.cancel(f'tick failed: {exc}')
            if self.generator.command.sent + self.lqr.command.sent == sent_before:
                self.lqr.send_safe_command()
            return
        if by_primitive == by_lqr:  # cannot happen: the LQR yields to the generator
            self.commands_per_tick_violations += 1
            self.diagnostics.count('commands_per_tick_violations')
        if self.tick_log is not None:
            source = self.generator.command if by_primitive else self.lqr.command
            self.tick_log.append((tick.stamp, 'primitive' if by_primitive else 'lqr',
                                  tuple(source.last)))
        self.classifier.finish_tick()
        self.generator.finish_tick()
        self.lqr.finish_tick()

    def _on_stale(self, silent: float) -> None:
        self.diagnostics.update(sensor_silence_s=silent)
        if not self._active:  # inactive: no command at all, not even the safe one
            self.diagnostics.set_level(diag.STALE, 'sensors stale (inactive: not commanding)')
            return
        self.classifier.on_stale(silent)
        self.generator.on_stale(silent)
        self.lqr.on_stale(silent)
        self.diagnostics.set_level(diag.STALE, 'sensors stale: safe command')

    def _on_resume(self) -> None:
        self.classifier.on_resume()
        self.generator.diagnostics.set_level(diag.OK, 'sensors back')
        self.lqr.on_resume()
        self.diagnostics.set_level(diag.OK, 'running (sensors back)')


def main(args=None):
    """Run the composed reflex (a lifecycle node; active by itself unless autostart is false)."""
    from hip_reflex.nodes.runner import run_nodes
    return run_nodes(args, lambda: ReflexNode().nodes())
