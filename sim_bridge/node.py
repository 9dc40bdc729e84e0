"""
The ``sim_bridge`` ROS 2 node: the PyBullet SEA biped as a ros2_control-like robot.

Topics (defaults, all remappable; docs/interfaces.md):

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
``/robot_description``          std_msgs/String                out, once (transient local)
=============================== ============================== =========================

The control period is ``control_period_steps`` physics steps (default 1: the
state is published at the physics rate). In ``lockstep`` mode every command
advances one control period, so ``control_period_steps`` > 1 trades the
exchange rate (one DDS round trip per period) for speed.

QoS: see :mod:`sim_bridge.qos`.

Parameters: those of :mod:`sim_bridge.bridge_config` (descriptions, units
and ranges visible through ``ros2 param describe``) and the read-only robot
model ``robot.*`` / ``actuators.*`` of ``config/sim.yaml`` (``ros2 run hip_reflex
sim_bridge --ros-args --params-file config/sim.yaml``). Rejected values are reported with a
reason naming the parameter, at start-up (YAML, ``-p``) as at run time.

The command timeout runs on simulation time, so it means the same in both
modes: the last valid command is applied for at most ``command_timeout``
simulated seconds, then the efforts are zero (and ``/diagnostics`` says so).
A reset also zeroes the efforts until the next command.

The bridge is the clock source: its own timers run on the steady (wall)
clock, never on ``/clock``. The published time is monotonic: a reset does
not make it jump back.

Everything that is not ROS lives in :mod:`sim_bridge.plant` (the robot),
:mod:`sim_bridge.command_filter`, :mod:`sim_bridge.pacing`,
:mod:`sim_bridge.messages` and :mod:`sim_bridge.bridge_config`; the state
topics are filled and published by :mod:`sim_bridge.state_publisher`.
"""

from dataclasses import replace
import sys
import time
from typing import Optional

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState
from sim_bridge import messages
from sim_bridge.bridge_config import (BRIDGE_PARAMETERS, BridgeConfig, sim_parameter_specs,
                                      validate_node_parameter)
from sim_bridge.command_filter import CommandFilter, CommandRejected
from sim_bridge.node_parameters import declare_node_parameters
from sim_bridge.pacing import LockstepGate, RealTimeFactorMeter, RealtimePacer
from sim_bridge.qos import CLOCK_QOS, COMMAND_QOS, DESCRIPTION_QOS, EVENT_QOS, STATE_QOS
from sim_bridge.runaway import runaway_reason
from sim_bridge.state_publisher import StatePublisher
from sim_bridge.urdf_model import build_urdf
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

_THROTTLE_S = 1.0  # [s] throttle of repeated error logs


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
        declare_node_parameters(self, self._sim_specs, self._sim_values)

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
        # The URDF the simulator loads, for RViz / Foxglove and for tools (latched).
        self._description_pub = self.create_publisher(String, 'robot_description',
                                                      DESCRIPTION_QOS)
        self._description_pub.publish(String(data=build_urdf(sim_config)))
        self._time_step_ns = messages.seconds_to_nanoseconds(self._plant.time_step)
        self._time_offset_ns = 0  # bridge time = offset + plant time (monotonic over resets)

        self._filter = CommandFilter(len(self.config.joints), self.config.command_timeout)
        self._counters = messages.HealthCounters()
        self._gate = LockstepGate(self.config.lockstep_timeout)
        self._pacer = RealtimePacer(self._plant.time_step, self.config.max_catch_up_steps,
                                    self.config.real_time_factor)
        self._rtf_meter = RealTimeFactorMeter()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)

        self._joint_pub = self.create_publisher(JointState, 'joint_states', STATE_QOS)
        self._imu_pub = self.create_publisher(Imu, 'imu/data', STATE_QOS)
        self._clock_pub = self.create_publisher(ClockMsg, 'clock', CLOCK_QOS)
        self._truth_pub = self.create_publisher(Odometry, '~/ground_truth', STATE_QOS)
        self._foot_pub = self.create_publisher(PointStamped, '~/foot', STATE_QOS)
        self._state_publisher = StatePublisher(self._joint_pub, self._imu_pub, self._clock_pub,
                                               self._truth_pub, self._foot_pub,
                                               self._time_step_ns)
        self._diag_pub = self.create_publisher(DiagnosticArray, 'diagnostics', EVENT_QOS)
        self.create_subscription(Float64MultiArray, 'effort_controller/commands',
                                 self._on_command, COMMAND_QOS)
        self.create_subscription(WrenchStamped, 'push', self._on_push, EVENT_QOS)
        self.create_subscription(TwistStamped, '~/impulse', self._on_impulse, EVENT_QOS)
        self.create_service(Trigger, '~/reset', self._on_reset)

        self._observation = self._plant.reset(**self.config.initial_state)
        self._started = True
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
                validate_node_parameter(param.name, param.value, self._sim_specs,
                                        self._sim_values)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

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

        Realtime with ``hold_until_command`` and no command yet: advance the time
        only (the robot held at its start or reset state).  Publishes the state
        at the end of each control period (``control_period_steps``); returns
        True when it did.
        """
        if (self.config.mode == 'realtime' and self.config.hold_until_command
                and self._filter.command_age(self.sim_time) is None):
            # On the gantry until the controller commands: time runs, the robot stays
            # at its start (or reset) state, no physics step.
            self._time_offset_ns += self._time_step_ns
        else:
            self._observation = self._plant.step(self._filter.efforts(self.sim_time))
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
        sim_ns = self._sim_time_ns
        self._state_publisher.publish(self._observation, sim_ns,
                                      messages.stamp_from_nanoseconds(sim_ns), self.config,
                                      force_clock)

    def _on_runaway(self, reason: str) -> None:
        """
        Report a simulation blow-up as ERROR and reset the robot to standing.

        The runaway state is never published: the reset state is (as after
        ``~/reset``), so no controller sees the blown-up numbers.
        """
        self._counters.runaway_caught(f'{reason} at t = {self.sim_time:.3f} s')
        self.get_logger().error(f'simulation runaway ({self._counters.last_runaway}): robot reset '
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
        self._counters.disturbance_rejected(reason)
        self.get_logger().error(reason, throttle_duration_sec=_THROTTLE_S)

    def _on_push(self, msg: WrenchStamped) -> None:
        try:
            force, torque = messages.push_wrench(msg.wrench, msg.header.frame_id,
                                                 self.config.world_frame_id)
            self._plant.apply_push(force, torque, self.config.push_duration)
        except ValueError as exc:
            self._reject_disturbance(f'rejected /push: {exc}')
            return
        self.get_logger().info(
            f'push: force {force.tolist()} N, torque {torque.tolist()} N m for '
            f'{self.config.push_duration} s at t = {self.sim_time:.3f} s')

    def _on_impulse(self, msg: TwistStamped) -> None:
        try:
            delta_x_dot, delta_theta_dot, ignored = messages.impulse_twist(msg.twist)
            self._plant.apply_impulse(delta_x_dot=float(delta_x_dot),
                                      delta_theta_dot=float(delta_theta_dot))
        except ValueError as exc:
            self._reject_disturbance(f'rejected impulse: {exc}')
            return
        self._observation = self._plant.observe()
        if any(v != 0.0 for v in ignored.values()):
            self.get_logger().warn(
                f'impulse: planar robot, ignored {ignored}', throttle_duration_sec=_THROTTLE_S)
        self.get_logger().info(
            f'impulse: delta x_dot {delta_x_dot} m/s, delta theta_dot {delta_theta_dot} rad/s '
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
        health = self._counters.health(
            self.config, now, status, self._rtf_meter.sample(time.monotonic(), now),
            self._observation.truth, self._gate.timeout_count, self._pacer.dropped_steps)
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
