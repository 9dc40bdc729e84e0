"""
What the primitive generator reports: ``~/plan``, ``~/active`` and its diagnostics.

On every new primitive (the push's, a residual stage, a re-plan) the plan is
published on ``~/plan`` (latched: the hip and knee efforts from each switching
time on) and ``~/active`` = true; ``~/active`` = false when the generator stops
commanding.  The diagnostics of a planned push (primitive, margin, solve
time; ERROR 'step required' for an unrecoverable one, WARN 'the last push
required a step' after it) and of the online identification (the identified
gains; WARN while the model gate is closed) are set here too.
"""

from hip_reflex.control.command import Mode
from hip_reflex.model.leg_kinematics import standing_pose
from hip_reflex.model.virtual_leg import joint_efforts
from hip_reflex.nodes import diagnostics as diag
from hip_reflex.nodes.conversions import duration_to_msg, stamp_to_msg
from hip_reflex.nodes.report import DisturbanceReport
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

#: Latched, reliable: a late subscriber still learns the last plan / activity.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


class GeneratorReport:
    """
    Publish the generator's plans and activity; keep its diagnostics.

    Parameters
    ----------
    node : rclpy.node.Node
        The generator (publishers ``~/plan``, ``~/active``; its logger).
    diagnostics : hip_reflex.nodes.diagnostics.DiagnosticsReporter
        The generator's diagnostic status.

    """

    def __init__(self, node, diagnostics: diag.DiagnosticsReporter):
        self._logger = node.get_logger()
        self.diagnostics = diagnostics
        self._plan_pub = node.create_publisher(JointTrajectory, '~/plan', LATCHED_QOS)
        self._active_pub = node.create_publisher(Bool, '~/active', LATCHED_QOS)
        self.active = False  #: ``~/active`` as last published
        self._last_primitive = None
        self._reported_windows = 0
        self._identifier_builds = None
        self._trusted = True

    def publish_active(self, active: bool) -> None:
        """Publish ``~/active``."""
        self._active_pub.publish(Bool(data=bool(active)))

    def publish_new_plan(self, config, cmd, est) -> None:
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
                config, start, est.theta, est.x,
                [0.0] + [float(t) for t in primitive.switch_times()], primitive))
        if not self.active:
            self.active = True
            self.publish_active(True)

    def finish(self) -> None:
        """Report that the generator stopped commanding: ``~/active`` = false, diagnostics back."""
        self.active = False
        self._last_primitive = None
        self.publish_active(False)
        if self.diagnostics.level == diag.ERROR:
            # The best effort is over: keep it visible, but the robot is under the LQR.
            self.diagnostics.set_level(diag.WARN, 'best effort done; the last push required '
                                       'a step')
        elif self.diagnostics.level != diag.STALE:
            self.diagnostics.set_level(diag.OK, 'standing: no primitive')

    def plan(self, config, report: DisturbanceReport, cmd, solve_us: float) -> None:
        """Report in the diagnostics a push the Commander just planned (or found unrecoverable)."""
        if cmd.mode is Mode.UNRECOVERABLE:
            duration = config.best_effort_duration
            self.diagnostics.update(last_s0=report.s0, case=report.case, kind='BEST_EFFORT',
                                    T=duration, a=1.0, b=1.0, solve_time_us=solve_us,
                                    margin=report.margin, reason=cmd.reason)
            self.diagnostics.count('unrecoverable_pushes')
            self.diagnostics.set_level(diag.ERROR, f'step required: {cmd.reason}')
            self._logger.error(f'unrecoverable push, step required: {cmd.reason}')
            sign = 1 if report.s0 >= 0.0 else -1
            tau = sign * config.shared.lipfm.tau_max
            self._plan_pub.publish(self._trajectory(config, report.stamp, report.state.theta,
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
        what = f'{config.controller}: {primitive.kind}'
        if report.margin < config.shared.margin_warn:
            self.diagnostics.set_level(diag.WARN, f'{what} running, small margin '
                                       f'{report.margin:.3f}')
        else:
            self.diagnostics.set_level(diag.OK, f'{what} running')

    def identification(self, commander, identifier_builds: int) -> None:
        """
        Report the online identification in the diagnostics (when a window was fitted).

        ``identifier_builds`` counts the identifiers made so far: a new one
        restarts the count of reported windows.
        """
        if identifier_builds != self._identifier_builds:
            self._identifier_builds = identifier_builds
            self._reported_windows = 0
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
                self._logger.info('identified torque gains back within '
                                  'adaptation.model_tolerance: primitives enabled')
                if self.diagnostics.level == diag.WARN:
                    self.diagnostics.set_level(diag.OK, 'standing: model within tolerance')
            else:
                why = (f'identified torque gains off the lipfm model (a x{ratio_a:.3f}, '
                       f'c x{ratio_c:.3f}): primitives disabled, LQR only; re-identify '
                       'the robot and set lipfm.*')
                self._logger.warning(why)
                self.diagnostics.count('model_gate_closed')
                self.diagnostics.set_level(diag.WARN, why)

    def _trajectory(self, config, stamp: float, theta: float, x: float, times, primitive,
                    torques=None) -> JointTrajectory:
        """Hip and knee efforts from each switching time on (knee: see planned_efforts)."""
        shared = config.shared
        model = shared.model
        if torques is None:
            torques = [float(primitive.torque(t)) for t in times]
        msg = JointTrajectory()
        msg.header.stamp = stamp_to_msg(stamp)
        msg.joint_names = list(model.joint_names)
        for t, tau in zip(times, torques):
            point = JointTrajectoryPoint()
            point.effort = list(planned_efforts(model, theta, x, shared, tau))
            point.time_from_start = duration_to_msg(t)
            msg.points.append(point)
        return msg


def planned_efforts(model, theta: float, x: float, config, tau: float):
    """
    Planned joint efforts for hip torque ``tau``.

    The knee effort is feedback on the measured height in the control path;
    in the plan it is the height-hold effort for ``tau`` at the frozen initial
    state, with the legs in the standing pose for that trunk pitch and the CoM
    at z0 (what the hold aims for).
    """
    q_hip, q_knee = standing_pose(model, pitch=theta)
    return joint_efforts(model, tau, theta, q_hip, q_knee, x, model.com_height, 0.0,
                         gains=config.height_gains)
