"""
``lqr_fallback``: holds balance while standing and after each primitive.

Saturated LQR on the LIPFM (paper Eq. 39): ``tau = clip(-K s, +-tau_max)``
with ``s = [x, x_dot, theta, theta_dot]`` (the law of
``hip_reflex.control.lqr.lqr_torque``) and
``K`` from the ``q`` (diagonal of Q) and ``r`` parameters
(``hip_reflex.control.lqr.design_lqr``, recomputed when
either changes; a Q/R that gives no stabilising gain is refused).  Knees: the
same virtual-leg height hold as the generator.

Defaults: the tuned weights (``hip_reflex.control.control_defaults.TUNED_Q``,
``TUNED_R``) on the shared ``lipfm.*`` model (by default the identified one),
i.e. ``control_defaults.tuned_gain()``.

One control path (composed mode): in ``reflex_node`` every tick's torque
comes from the generator's Commander (``hip_reflex.control.commander.Commander``,
the code that the no-ROS runner and every sweep tick too).  When no
primitive covers the tick, this node publishes the Commander's STANDING
command (the saturated LQR with the gain re-designed by the online
identification, on the deviation from the stable orbit after a closed-loop
hand-over); it computes no law of its own.  Its ``q`` and ``r`` give the
Commander's configured gain.  Standalone the node ticks a Commander of its
own with ``controller='lqr'`` (pushes ignored, no identification): the same
code, the saturated LQR with the configured gain.

Single commander: in each tick the LQR commands only if no primitive covers
the tick.  In ``reflex_node`` it asks the generator in-process
(``primitive_active(stamp)``), so exactly one command goes out per tick by
construction.  Standalone it yields while the generator's ``~/active`` is true
or the tick's stamp lies inside the last ``~/plan``'s window
``[header.stamp, header.stamp + T)`` (until ``~/active`` turns false: a
closed-loop follower hands over on the state, possibly before T); those
arrive over DDS, so a tick can race a fresh plan (see docs/nodes.md).

STALE: the safe command (``hip_reflex.control.efforts.safe_efforts``: hips 0, knees the
gravity feed-forward on the last good estimate) every watchdog period, until
the sensors return.
"""

from dataclasses import dataclass
from typing import Callable, Optional, Tuple

from hip_reflex.control.commander import Commander, CommanderConfig
from hip_reflex.control.control_defaults import TUNED_Q, TUNED_R
from hip_reflex.control.efforts import safe_efforts
from hip_reflex.control.lqr import design_lqr
from hip_reflex.estimation.adaptation import AdaptationConfig
from hip_reflex.nodes import diagnostics as diag
from hip_reflex.nodes.commands import CommandOutput
from hip_reflex.nodes.conversions import make_estimator, stamp_to_seconds
from hip_reflex.nodes.managed import ManagedNode
from hip_reflex.nodes.params import ParameterRejected, ParamSpec, ValidatedParameters
from hip_reflex.nodes.sensor_input import SensorInput
from hip_reflex.nodes.shared import shared_config_from, SHARED_SPECS, SharedConfig
import numpy as np
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool
from trajectory_msgs.msg import JointTrajectory

LQR_SPECS = SHARED_SPECS + (
    ParamSpec('q', [float(v) for v in TUNED_Q], 'Diagonal of the LQR state weight Q for '
              '[x, x_dot, theta, theta_dot] (units 1/m^2, s^2/m^2, 1/rad^2, s^2/rad^2); '
              'default: the tuned weights (docs/control.md)',
              'mixed, see description', 0.0, 1.0e9, length=4),
    ParamSpec('r', float(TUNED_R), 'LQR input weight R on the hip torque (default: tuned)',
              '1/(N m)^2', 1.0e-9, 1.0e9),
)


@dataclass(frozen=True)
class LqrConfig:
    """
    Frozen configuration of the LQR fallback.

    Attributes
    ----------
    shared : SharedConfig
    q : tuple of 4 float
        Diagonal of Q.
    r : float
        R.
    gain : tuple of 4 float
        K [N m per unit state], ``tau = -K s``.

    """

    shared: SharedConfig
    q: Tuple[float, float, float, float]
    r: float
    gain: Tuple[float, float, float, float]


def lqr_config_from(values) -> LqrConfig:
    """Build the :class:`LqrConfig` (designs K); raise ParameterRejected naming q/r."""
    shared = shared_config_from(values)
    q = tuple(float(v) for v in values['q'])
    r = float(values['r'])
    try:
        gain = np.asarray(design_lqr(shared.lipfm, q, r), dtype=float).reshape(-1)
    except ValueError as exc:
        raise ParameterRejected(f'q/r: no LQR gain for q={list(q)}, r={r}: {exc}') from exc
    if gain.shape != (4,) or not np.all(np.isfinite(gain)):
        raise ParameterRejected(f'q/r: LQR gain is not 4 finite numbers: {gain!r}')
    return LqrConfig(shared=shared, q=q, r=r, gain=tuple(float(k) for k in gain))


class LqrFallback(ManagedNode):
    """
    The LQR fallback node.

    Parameters
    ----------
    standalone : bool
        True: subscribe the sensors and the generator's ``~/active`` and
        ``~/plan`` itself, with a lifecycle of its own
        (:mod:`hip_reflex.nodes.managed`); False: driven by ``reflex_node``
        through :meth:`step` and its transitions.
    primitive_active : callable, optional
        In-process arbiter ``primitive_active(stamp) -> bool`` (composed mode).
    command_source : callable, optional
        In-process ``command_source() -> hip_reflex.control.commander.Command``: the
        Commander's command of the current tick, which this node publishes
        when no primitive covers the tick (composed mode: one control path).
    **kwargs
        Passed to ``rclpy.lifecycle.LifecycleNode``.

    """

    def __init__(self, standalone: bool = True,
                 primitive_active: Optional[Callable[[float], bool]] = None,
                 command_source: Optional[Callable[[], object]] = None, **kwargs):
        super().__init__('lqr_fallback', managed_alone=standalone, **kwargs)
        self.diagnostics = diag.DiagnosticsReporter(self)
        self.parameters = ValidatedParameters(self, LQR_SPECS, lqr_config_from, self._on_config)
        self.command = CommandOutput(self, self.diagnostics)
        self._primitive_active = primitive_active or self._remote_primitive_active
        self._command_source = command_source
        self._remote_active = False
        self._remote_window = None  # (start, end) [s] of the last ~/plan
        self.stale = False
        self._last_estimate = None
        self._own = (None, None)  # (LqrConfig, Commander) of the standalone node
        self._report_gain()
        self.diagnostics.set_level(diag.OK, 'holding balance')
        self.sensor_input = None
        if standalone:
            latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.create_subscription(Bool, 'primitive_generator/active', self._on_active,
                                     latched)
            self.create_subscription(JointTrajectory, 'primitive_generator/plan',
                                     self._on_plan, latched)
            self.sensor_input = SensorInput(
                self, make_estimator(self.config.shared), lambda: self.config.shared.tick,
                self.diagnostics, self.step, self.on_stale, self.on_resume)
        self.autostart()

    @property
    def config(self) -> LqrConfig:
        """Return the current frozen configuration."""
        return self.parameters.config

    def _on_config(self, config: LqrConfig) -> None:
        self._report_gain()
        self.get_logger().info(f'LQR gain recomputed: K = {list(config.gain)}')
        if self.sensor_input is not None:
            self.sensor_input.set_estimator(make_estimator(config.shared))
            self.sensor_input.restart_watchdog()

    def _report_gain(self) -> None:
        self.diagnostics.update(**{f'K{i}': k for i, k in enumerate(self.config.gain)})

    # ------------------------------------------------------------------ control path
    def step(self, tick) -> bool:
        """
        Command the tick unless a primitive covers it; return whether it commanded.

        Composed: the Commander's command of this tick (``command_source``);
        standalone: the command of its own Commander (``controller='lqr'``: the
        saturated LQR ``clip(-K s, +-tau_max)``, paper Eq. 39).
        """
        est = tick.estimate
        self._last_estimate = est
        if not self._active:
            self.diagnostics.count('ticks_inactive')
            return False
        if self._primitive_active(tick.stamp):
            return False
        config = self.config
        model = config.shared.model
        if self._command_source is not None:
            efforts = self._command_source().efforts  # the Commander's: one control path
        else:
            efforts = self._own_commander(config).tick(tick.stamp, est).efforts
        self.command.publish(efforts, model)
        return True

    def _own_commander(self, config: LqrConfig) -> Commander:
        """Return the standalone node's Commander, rebuilt when the configuration changed."""
        if self._own[0] is not config:
            shared = config.shared
            commander_config = CommanderConfig(
                controller='lqr', lqr_gain=tuple(config.gain), lqr_weights=(config.q, config.r),
                control_period=1.0 / shared.tick.control_rate,
                sensor_timeout=shared.tick.sensor_timeout, height_gains=shared.height_gains,
                adaptation=AdaptationConfig(enabled=False), payload=shared.payload)
            self._own = (config, Commander(shared.model, commander_config, shared.lipfm))
        return self._own[1]

    def finish_tick(self) -> None:
        """Work after the command is out (none)."""

    def safe_command(self):
        """Return the safe command [N m]: hips 0, knees the gravity feed-forward."""
        return safe_efforts(self.config.shared.model, self._last_estimate)

    def send_safe_command(self) -> None:
        """Publish the safe command (hips 0, knees the gravity feed-forward)."""
        self.command.publish(self.safe_command(), self.config.shared.model)

    def final_command(self) -> None:
        """
        Send one final safe command: the process stops (SIGINT, SIGTERM).

        Hips 0 N m, knees the gravity feed-forward on the last estimate (the
        STALE command, :func:`hip_reflex.control.efforts.safe_efforts`), and wait up to
        0.5 s until the robot's effort controller acknowledged it.  A
        ros2_control forward command controller keeps applying the last
        command it got, so the robot's controller needs a command timeout of
        its own for the case the reflex dies without a word (docs/nodes.md).
        """
        if not self._active:  # inactive: its final safe command went out at deactivate
            return
        self.send_safe_command()
        if not self.command.wait_delivered(0.5):
            self.get_logger().warning('final safe command not acknowledged within 0.5 s')

    def on_stale(self, silent: float) -> None:
        """Sensors silent: send the safe command (while active), report STALE."""
        if self._active:
            self.send_safe_command()
        if not self.stale:
            self.stale = True
            self.diagnostics.count('stale_episodes')
        self.diagnostics.update(sensor_silence_s=silent)
        self.diagnostics.set_level(diag.STALE, 'sensors stale: safe command (hips 0, knees '
                                   'standing feed-forward)')

    def deactivated(self, why: str) -> None:
        """Inactive: one final safe command, then none."""
        self.send_safe_command()
        self.diagnostics.set_level(diag.OK, f'inactive ({why}): not commanding (one final '
                                   'safe command sent)')

    def activated(self) -> None:
        """Active: hold balance from the next tick on."""
        self.diagnostics.set_level(diag.OK, 'holding balance')

    def on_resume(self) -> None:
        """Sensors back: leave STALE."""
        self.stale = False
        self.diagnostics.set_level(diag.OK, 'holding balance (sensors back)')

    # ------------------------------------------------------------------ standalone arbiter
    def _remote_primitive_active(self, stamp: float) -> bool:
        if self._remote_active:
            return True
        window = self._remote_window
        return window is not None and window[0] <= stamp < window[1]

    def _on_active(self, msg: Bool) -> None:
        self._remote_active = bool(msg.data)
        if not self._remote_active:
            # The generator stopped commanding (a closed-loop hand-over may come before T).
            self._remote_window = None

    def _on_plan(self, msg: JointTrajectory) -> None:
        try:
            start = stamp_to_seconds(msg.header.stamp)
            last = msg.points[-1].time_from_start
            self._remote_window = (start, start + last.sec + last.nanosec * 1e-9)
        except (IndexError, AttributeError) as exc:
            self.diagnostics.count('malformed_plan')
            self.get_logger().warning(f'dropped a malformed plan: {exc}',
                                      throttle_duration_sec=5.0)


def main(args=None):
    """Run ``lqr_fallback`` standalone."""
    from hip_reflex.nodes.runner import run_nodes
    return run_nodes(args, lambda: [LqrFallback(standalone=True)])
