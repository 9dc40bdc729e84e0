"""
The primitive generator's parameters and its frozen configuration.

:data:`GENERATOR_SPECS` declares the ROS parameters of ``primitive_generator``
(the shared robot, LIPFM and tick settings, the controller, the planner's
budget and limits, the closed-loop followers, the online identification and
the best effort); :func:`generator_config_from` validates a set of values into
a :class:`GeneratorConfig`, whose :class:`~hip_reflex.control.commander.CommanderConfig`
the generator's Commander is built from.
"""

from dataclasses import dataclass

from hip_reflex.control.commander_config import CommanderConfig
from hip_reflex.control.control_defaults import (lqr_gain, MU, THETA_MAX, TORQUE_HEADROOM,
                                                 TUNED_Q, TUNED_R)
from hip_reflex.control.replanner import ClosedLoopConfig, CONTROLLERS
from hip_reflex.estimation.adaptation import AdaptationConfig
from hip_reflex.nodes.params import ParameterRejected, ParamSpec
from hip_reflex.nodes.shared import shared_config_from, SHARED_SPECS, SharedConfig

_DEFAULT_CLOSED = ClosedLoopConfig()
_DEFAULT_ADAPTATION = AdaptationConfig()

GENERATOR_SPECS = SHARED_SPECS + (
    ParamSpec('controller', 'closed_loop', 'Who follows a push: ' + ', '.join(CONTROLLERS)
              + ' (closed_loop: the closed-loop reflex; open_loop: the paper primitive; '
              'pratt: single bang; lqr: no primitive); takes effect between pushes', '-'),
    ParamSpec('enabled', True, 'Plan and stream primitives; false: the LQR alone commands '
              '(pushes are still detected and reported), the same as controller lqr', '-'),
    ParamSpec('torque_headroom', TORQUE_HEADROOM, 'Fraction kappa of tau_max the primitives are '
              'planned with (the rest is feedback headroom)', '-', 0.05, 1.0),
    ParamSpec('theta_max', THETA_MAX, 'Trunk pitch limit of the planner; 0: not checked',
              'rad', 0.0, 3.14),
    ParamSpec('mu', MU, 'Friction coefficient checked by the planner; 0: not checked',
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
            adaptation=adaptation, lqr_weights=(TUNED_Q, TUNED_R), payload=shared.payload)
    except ValueError as exc:
        raise ParameterRejected(f'closed_loop / commander settings: {exc}') from exc
    return GeneratorConfig(shared=shared, controller=commander.controller, enabled=enabled,
                           best_effort_duration=float(values['best_effort_duration']),
                           commander=commander)
