"""
The ``sim_bridge`` ROS 2 node: the PyBullet SEA biped as a ros2_control-like robot.

Topics (defaults, all remappable; DESIGN.md 3.2):

=============================== ============================== =========================
topic                           type                           direction
=============================== ============================== =========================
``/joint_states``               sensor_msgs/JointState         out, every control period
``/imu/data``                   sensor_msgs/Imu                out, every control period
``/clock``                      rosgraph_msgs/Clock            out, every control period
``/sim_bridge/ground_truth``    nav_msgs/Odometry              out, every period (if heard)
``/sim_bridge/foot``            geometry_msgs/PointStamped     out, every period (if heard)
``/diagnostics``                diagnostic_msgs/DiagnosticArray out, ``diagnostics_period``
``/effort_controller/commands`` std_msgs/Float64MultiArray     in, ``data[i]`` -> joints[i]
``/push``                       geometry_msgs/WrenchStamped    in, for ``push_duration``
``/sim_bridge/impulse``         geometry_msgs/TwistStamped     in, Δẋ = linear.x, Δθ̇ = angular.y
``/sim_bridge/reset``           std_srvs/Trigger               service
=============================== ============================== =========================

The control period is ``control_period_steps`` physics steps (default 1: the
state is published at the physics rate). In ``lockstep`` mode every command
advances one control period, so ``control_period_steps`` > 1 trades the
exchange rate (one DDS round trip per period) for speed.

QoS: the state topics are published RELIABLE, KEEP_LAST 10, VOLATILE, like
ros2_control's joint_state_broadcaster and imu_sensor_broadcaster
(SystemDefaultsQoS). A reliable publisher matches both reliable subscribers
and BEST_EFFORT ones such as ``qos_profile_sensor_data`` (the reflex), whereas a
best-effort publisher would not match a reliable subscriber. ``/clock`` uses
KEEP_LAST 1 BEST_EFFORT, which is what rclpy's TimeSource subscribes with
(rclcpp's ClockQoS). The command subscription is RELIABLE KEEP_LAST 1: only
the newest command matters, a queued stale one must not be applied late.

Parameters (all in :data:`sim_bridge.bridge_config.BRIDGE_PARAMETERS`, with
descriptions, units and ranges visible through ``ros2 param describe``):
``mode`` (realtime | lockstep), ``joints``, ``gui``, ``command_timeout`` [s
sim], ``lockstep_timeout`` [s wall], ``push_duration`` [s sim],
``real_time_factor``, ``max_catch_up_steps``, ``control_period_steps``,
``clock_period_steps`` (``/clock`` every that many steps, default 10),
``diagnostics_period`` [s wall], ``imu_frame_id``, ``world_frame_id``,
``com_frame_id``, ``initial_x`` / ``initial_x_dot`` / ``initial_theta`` /
``initial_theta_dot`` (perturbation at start and on every reset), and the IMU
variances; plus the read-only robot model ``robot.*`` and ``actuators.*`` of
``config/sim.yaml`` (``ros2 run hip_reflex sim_bridge --ros-args --params-file
config/sim.yaml``). Rejected values are reported with a reason naming the
parameter, at start-up (YAML, ``-p``) as at run time.

The command timeout runs on simulation time, so it means the same in both
modes: the last valid command is applied for at most ``command_timeout``
simulated seconds, then the efforts are zero (and ``/diagnostics`` says so).
A reset also zeroes the efforts until the next command.

The bridge is the clock source: its own timers run on the steady (wall)
clock, never on ``/clock``. The published time is monotonic: a reset does
not make it jump back.

Everything that is not ROS lives in :mod:`sim_bridge.plant` (the robot),
:mod:`sim_bridge.command_filter`, :mod:`sim_bridge.pacing`,
:mod:`sim_bridge.messages` and :mod:`sim_bridge.bridge_config`.
"""

from dataclasses import replace
import re
import sys
import time
from typing import Optional

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState
from sim_bridge import messages
from sim_bridge.bridge_config import (BRIDGE_PARAMETERS, BridgeConfig, BridgeParameterError,
                                      ParameterSpec, sim_parameter_specs, validate_parameter)
from sim_bridge.command_filter import CommandFilter, CommandRejected
from sim_bridge.pacing import LockstepGate, RealTimeFactorMeter, RealtimePacer
from sim_bridge.plant import runaway_reason
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

#: Sensor topics: reliable (matches reliable and best-effort subscribers).
STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
#: /clock: as rclpy's TimeSource subscribes (rclcpp ClockQoS).
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.BEST_EFFORT)
#: Effort commands: reliable, newest only.
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE)
#: Disturbances and diagnostics: reliable, every message counts.
EVENT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE)

_THROTTLE_S = 1.0  # [s] throttle of repeated error logs


def _descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """Build the rcl_interfaces ParameterDescriptor of a spec."""
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.choices:
        desc.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    if spec.minimum is not None and spec.maximum is not None:
        if isinstance(spec.default, int) and not isinstance(spec.default, bool):
            desc.integer_range = [IntegerRange(from_value=int(spec.minimum),
                                               to_value=int(spec.maximum), step=1)]
        else:
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(spec.minimum), to_value=float(spec.maximum), step=0.0)]
    return desc


class SimBridgeNode(Node):
    """
    ROS 2 node that plays the simulated biped (see the module docstring).

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (for example ``parameter_overrides``
        or ``context``); the node name is ``sim_bridge``.

    Raises
    ------
    rclpy.exceptions.InvalidParameterValueException
        If a parameter (from YAML or overrides) is rejected; the reason names it.
    sim_bridge.config.SimConfigError
        If the robot parameters are inconsistent with each other.

    """

    def __init__(self, **kwargs):
        super().__init__('sim_bridge', **kwargs)
        try:
            self._setup()
        except BaseException:
            # Leave no half-built node behind (its name would shadow the next one's
            # /rosout publisher).
            self.destroy_node()
            raise

    def _setup(self) -> None:
        if self.get_parameter('use_sim_time').value:  # declared by rclpy before our callback
            raise InvalidParameterValueException(
                'use_sim_time', True, 'use_sim_time must stay false: sim_bridge publishes /clock')
        self._started = False
        self._sim_values: dict = {}
        self._sim_specs = {spec.name: spec for spec in sim_parameter_specs()}
        # Registered before declaring, so YAML and override values are validated too.
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        for spec in BRIDGE_PARAMETERS:
            self.declare_parameter(spec.name, spec.default, _descriptor(spec))
        # com_height last: its cross-check against the leg lengths sees their final values.
        for name in sorted(self._sim_specs, key=lambda n: n == 'robot.com_height'):
            spec = self._sim_specs[name]
            value = self.declare_parameter(name, spec.default, _descriptor(spec)).value
            self._sim_values[name] = value

        self.config = BridgeConfig.from_parameters(
            {spec.name: self.get_parameter(spec.name).value for spec in BRIDGE_PARAMETERS})
        from sim_bridge.config import SimConfig
        sim_config = SimConfig.from_dict(self._sim_values)
        if sim_config.joint_names != self.config.joints:
            raise InvalidParameterValueException(
                'joints', list(self.config.joints),
                f'joints {list(self.config.joints)} and robot.joint_names '
                f'{list(sim_config.joint_names)} disagree; set both to the same names')
        from sim_bridge.plant import BipedPlant  # pybullet: imported only when needed
        self._plant = BipedPlant(sim_config, gui=self.config.gui)
        self._time_step_ns = messages.seconds_to_nanoseconds(self._plant.time_step)
        self._time_offset_ns = 0  # bridge time = offset + plant time (monotonic over resets)

        self._filter = CommandFilter(len(self.config.joints), self.config.command_timeout)
        self._rejected_at_last_report = 0
        self._rejected_disturbances = 0
        self._last_disturbance_rejection = ''
        self._runaways = 0  # simulation blow-ups caught (and reset)
        self._last_runaway = ''
        self._gate = LockstepGate(self.config.lockstep_timeout)
        self._pacer = RealtimePacer(self._plant.time_step, self.config.max_catch_up_steps,
                                    self.config.real_time_factor)
        self._rtf_meter = RealTimeFactorMeter()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)

        self._joint_msg, self._imu_msg = JointState(), Imu()
        self._variances = (None, None)  # (config, ImuVariances) of the IMU message
        self._truth_msg, self._clock_msg = Odometry(), ClockMsg()
        self._joint_pub = self.create_publisher(JointState, 'joint_states', STATE_QOS)
        self._imu_pub = self.create_publisher(Imu, 'imu/data', STATE_QOS)
        self._clock_pub = self.create_publisher(ClockMsg, 'clock', CLOCK_QOS)
        self._truth_pub = self.create_publisher(Odometry, '~/ground_truth', STATE_QOS)
        self._foot_pub = self.create_publisher(PointStamped, '~/foot', STATE_QOS)
        self._foot_msg = PointStamped()
        self._diag_pub = self.create_publisher(DiagnosticArray, 'diagnostics', EVENT_QOS)
        self.create_subscription(Float64MultiArray, 'effort_controller/commands',
                                 self._on_command, COMMAND_QOS)
        self.create_subscription(WrenchStamped, 'push', self._on_push, EVENT_QOS)
        self.create_subscription(TwistStamped, '~/impulse', self._on_impulse, EVENT_QOS)
        self.create_service(Trigger, '~/reset', self._on_reset)

        self._observation = self._plant.reset(**self.config.initial_state)
        self._started = True
        self._clock_published_ns = -1  # [ns] sim time of the last /clock
        self._publish_state(force_clock=True)
        self._rtf_meter.sample(time.monotonic(), self.sim_time)
        if self.config.mode == 'lockstep':
            self._lockstep_timer = self.create_timer(
                self.config.lockstep_timeout, self._on_lockstep_timeout, clock=self._steady)
            self._gate.published(time.monotonic())
        else:
            self._pacer.start(time.monotonic(), self.sim_time)
            # One physics step per tick at real time or slower; faster than real time
            # the tick stays at one step of wall time and takes several steps.
            period = self._plant.time_step / min(1.0, self.config.real_time_factor)
            self._realtime_timer = self.create_timer(period, self._on_realtime_tick,
                                                     clock=self._steady)
        self._diag_timer = self.create_timer(
            self.config.diagnostics_period, self._publish_diagnostics, clock=self._steady)
        self.get_logger().info(
            f'sim_bridge up: mode={self.config.mode}, actuators={sim_config.actuator_mode}, '
            f'time step {self._plant.time_step} s, joints {list(self.config.joints)}')

    # ------------------------------------------------------------------ time
    @property
    def sim_time(self) -> float:
        """Return the bridge's (monotonic) simulation time [s]."""
        return self._sim_time_ns * 1e-9

    @property
    def _sim_time_ns(self) -> int:
        return self._time_offset_ns + messages.seconds_to_nanoseconds(self._observation.time)

    @property
    def observation(self):
        """Return the latest ``sim_bridge.plant.Observation`` of the plant."""
        return self._observation

    # ------------------------------------------------------------ parameters
    def _on_set_parameters(self, parameters) -> SetParametersResult:
        for param in parameters:
            try:
                if param.name in self._sim_specs:
                    self._validate_sim_parameter(param.name, param.value)
                elif param.name == 'use_sim_time':
                    if param.value:
                        raise BridgeParameterError(
                            'use_sim_time must stay false: sim_bridge publishes /clock')
                else:
                    validate_parameter(param.name, param.value)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _validate_sim_parameter(self, name: str, value) -> None:
        """Check a robot parameter against the ones accepted so far (SimConfig rules)."""
        from sim_bridge.config import SimConfig, SimConfigError
        leaf = 'actuator_mode' if name == 'actuators.mode' else name.rsplit('.', 1)[-1]
        try:
            SimConfig.from_dict({**self._sim_values, name: value})
        except SimConfigError as exc:
            # Only a complaint about this very field rejects it here; a conflict
            # with a field declared later is reported when the config is built.
            if re.search(rf'\b{re.escape(leaf)}\b', str(exc)):
                raise BridgeParameterError(f'{name}: {exc}') from exc

    def _after_set_parameters(self, parameters) -> None:
        if not self._started:
            return
        changes = {p.name: p.value for p in parameters
                   if p.name in {s.name for s in BRIDGE_PARAMETERS}}
        if not changes:
            return
        self.config = replace(self.config, **changes)
        self._filter.command_timeout = self.config.command_timeout

    # ------------------------------------------------------------ stepping
    def _step(self) -> bool:
        """
        Advance the plant one physics step with the filtered command.

        Publishes the state at the end of each control period
        (``control_period_steps``); returns True when it did.
        """
        efforts = self._filter.efforts(self.sim_time)
        self._observation = self._plant.step(efforts)
        reason = runaway_reason(self._observation.truth)
        if reason:
            self._on_runaway(reason)
            return True
        self._unpublished_steps += 1
        if self._unpublished_steps < self.config.control_period_steps:
            return False
        self._publish_state()
        return True

    def _publish_state(self, force_clock: bool = False) -> None:
        self._unpublished_steps = 0
        obs = self._observation
        stamp = messages.stamp_from_nanoseconds(self._sim_time_ns)
        cfg = self.config
        # One message object per topic, refilled in place (cheaper than building).
        # Order: /clock first (every clock_period_steps; a sim-time controller
        # reading now() on the joint state then sees tick k), the IMU before the
        # joint state (a controller triggered by /joint_states usually has the IMU
        # sample of the same tick; DDS does not order across topics), ground truth last.
        sim_ns = self._sim_time_ns
        if force_clock or sim_ns - self._clock_published_ns >= \
                cfg.clock_period_steps * self._time_step_ns:
            self._clock_published_ns = sim_ns
            self._clock_msg.clock = stamp
            self._clock_pub.publish(self._clock_msg)
        if self._variances[0] is not cfg:  # built once per configuration
            self._variances = (cfg, messages.ImuVariances(
                cfg.imu_orientation_variance, cfg.imu_angular_velocity_variance,
                cfg.imu_linear_acceleration_variance))
        self._imu_pub.publish(messages.imu_message(
            obs.imu, stamp, cfg.imu_frame_id, self._variances[1], out=self._imu_msg))
        self._joint_pub.publish(messages.joint_state_message(
            obs.joints, stamp, cfg.joints, out=self._joint_msg))
        # The evaluation topics only while heard: a publish costs ~25 us even unheard.
        if self._truth_pub.get_subscription_count():
            self._truth_pub.publish(messages.ground_truth_message(
                obs.truth, stamp, cfg.world_frame_id, cfg.com_frame_id, out=self._truth_msg))
        if self._foot_pub.get_subscription_count():
            foot = self._foot_msg
            foot.header.stamp = stamp
            foot.header.frame_id = cfg.world_frame_id
            foot.point.x, foot.point.y, foot.point.z = (
                float(v) for v in obs.truth.foot_position_world)
            self._foot_pub.publish(foot)

    def _on_runaway(self, reason: str) -> None:
        """
        Report a simulation blow-up as ERROR and reset the robot to standing.

        The runaway state is never published: the reset state is (as after
        ``~/reset``), so no controller sees the blown-up numbers.
        """
        self._runaways += 1
        self._last_runaway = f'{reason} at t = {self.sim_time:.3f} s'
        self.get_logger().error(f'simulation runaway ({self._last_runaway}): robot reset '
                                'to standing')
        self._reset_plant()
        self._publish_diagnostics()

    def _on_realtime_tick(self) -> None:
        for _ in range(self._pacer.steps_due(time.monotonic(), self.sim_time)):
            self._step()

    def _on_lockstep_timeout(self) -> None:
        if self._gate.timeout_due(time.monotonic()):
            self._lockstep_advance()

    def _lockstep_advance(self) -> None:
        """Step one control period, publish, and wait for the next command."""
        while not self._step():
            pass
        self._gate.published(time.monotonic())
        self._lockstep_timer.reset()

    # ------------------------------------------------------------ callbacks
    def _on_command(self, msg: Float64MultiArray) -> None:
        try:
            self._filter.submit(msg.data, self.sim_time)
        except CommandRejected as exc:
            self.get_logger().error(f'dropped effort command: {exc}',
                                    throttle_duration_sec=_THROTTLE_S)
            return
        if self.config.mode == 'lockstep' and self._gate.on_command():
            self._lockstep_advance()

    def _reject_disturbance(self, reason: str) -> None:
        self._rejected_disturbances += 1
        self._last_disturbance_rejection = reason
        self.get_logger().error(reason, throttle_duration_sec=_THROTTLE_S)

    def _on_push(self, msg: WrenchStamped) -> None:
        try:
            frame = msg.header.frame_id
            if frame not in ('', self.config.world_frame_id):
                raise messages.MessageConversionError(
                    f'push frame_id {frame!r} is not supported; use '
                    f'{self.config.world_frame_id!r} (world-frame force and torque)')
            force = messages.vector3_values(msg.wrench.force, 'force')
            torque = messages.vector3_values(msg.wrench.torque, 'torque')
            self._plant.apply_push(force, torque, self.config.push_duration)
        except ValueError as exc:
            self._reject_disturbance(f'rejected /push: {exc}')
            return
        self.get_logger().info(
            f'push: force {force.tolist()} N, torque {torque.tolist()} N m for '
            f'{self.config.push_duration} s at t = {self.sim_time:.3f} s')

    def _on_impulse(self, msg: TwistStamped) -> None:
        try:
            delta = messages.vector3_values(msg.twist.linear, 'linear')
            delta_omega = messages.vector3_values(msg.twist.angular, 'angular')
            self._plant.apply_impulse(delta_x_dot=float(delta[0]),
                                      delta_theta_dot=float(delta_omega[1]))
        except ValueError as exc:
            self._reject_disturbance(f'rejected impulse: {exc}')
            return
        self._observation = self._plant.observe()
        ignored = {'linear.y': delta[1], 'linear.z': delta[2],
                   'angular.x': delta_omega[0], 'angular.z': delta_omega[2]}
        if any(v != 0.0 for v in ignored.values()):
            self.get_logger().warn(
                f'impulse: planar robot, ignored {ignored}', throttle_duration_sec=_THROTTLE_S)
        self.get_logger().info(
            f'impulse: delta x_dot {delta[0]} m/s, delta theta_dot {delta_omega[1]} rad/s '
            f'at t = {self.sim_time:.3f} s')

    def _reset_plant(self) -> None:
        """Reset the plant to standing (with ``initial_*``); time stays monotonic."""
        before_ns = self._sim_time_ns
        observation = self._plant.reset(**self.config.initial_state)
        self._observation = observation
        self._time_offset_ns = (before_ns + self._time_step_ns
                                - messages.seconds_to_nanoseconds(observation.time))
        self._filter.reset()
        self._publish_state(force_clock=True)
        if self.config.mode == 'lockstep':
            self._gate.published(time.monotonic())
            self._lockstep_timer.reset()
        else:
            self._pacer.start(time.monotonic(), self.sim_time)

    def _on_reset(self, request, response):
        try:
            self._reset_plant()
        except ValueError as exc:
            response.success = False
            response.message = f'reset failed: {exc}'
            return response
        response.success = True
        response.message = (f'reset to standing at t = {self.sim_time:.3f} s with '
                            f'{self.config.initial_state}')
        self.get_logger().info(response.message)
        return response

    # ---------------------------------------------------------- diagnostics
    def _publish_diagnostics(self) -> None:
        now = self.sim_time
        status = self._filter.status(now)
        truth = self._observation.truth
        health = messages.BridgeHealth(
            mode=self.config.mode,
            real_time_factor=self._rtf_meter.sample(time.monotonic(), now),
            target_real_time_factor=self.config.real_time_factor,
            sim_time=now,
            command=status,
            command_timeout=self.config.command_timeout,
            rejected_since_last_report=status.rejected_count - self._rejected_at_last_report,
            fallen=bool(truth.fallen),
            com_height=float(truth.com_position_world[2]),
            trunk_pitch=float(truth.trunk_pitch),
            lockstep_timeouts=self._gate.timeout_count,
            dropped_steps=self._pacer.dropped_steps,
            rejected_disturbances=self._rejected_disturbances,
            last_disturbance_rejection=self._last_disturbance_rejection,
            runaways=self._runaways, last_runaway=self._last_runaway)
        self._rejected_at_last_report = status.rejected_count
        stamp = messages.stamp_from_nanoseconds(self._sim_time_ns)
        self._diag_pub.publish(messages.diagnostic_array(
            stamp, messages.bridge_statuses(health)))

    def destroy_node(self) -> None:
        """Close the plant, then destroy the node."""
        plant: Optional[object] = getattr(self, '_plant', None)
        if plant is not None:
            plant.close()
        super().destroy_node()


def main(args=None) -> int:
    """
    Run the ``sim_bridge`` executable (``ros2 run hip_reflex sim_bridge``).

    One ``EventsExecutor`` spun with ``spin_once`` (see
    :mod:`hip_reflex.nodes.runner`: the same executor and signal handling as
    the reflex). SIGINT and SIGTERM only set a flag that the spin loop checks
    (rclpy's own signal handler is not installed: its shutdown from a second
    thread raced with the start-up here); the node is then destroyed cleanly.
    """
    from hip_reflex.nodes.runner import (init_with_signals, make_executor, shut_down,
                                         spin_until_shutdown)
    stop = init_with_signals(args)
    node, executor = None, None
    code = 0
    try:
        node = SimBridgeNode()
        executor = make_executor()
        executor.add_node(node)
        spin_until_shutdown(executor, stop)
    except (ValueError, InvalidParameterValueException) as exc:  # bad parameters
        print(f'sim_bridge: {exc}', file=sys.stderr)
        code = 1
    finally:
        shut_down(executor, [] if node is None else [node])
    return code


if __name__ == '__main__':
    sys.exit(main())
