"""
The control tick: sensor subscriptions, estimator, rate bound and watchdog.

One :class:`SensorInput` per process path that reads the sensors: the
composed ``reflex_node`` has exactly one, each standalone node has its own.

* ``/joint_states`` and ``/imu/data`` with sensor-data QoS
  (``qos_profile_sensor_data``: best effort, keep last 5).
* Both subscriptions are raw: each callback gets the serialized message and
  reads the fields the estimator needs from it (:mod:`hip_reflex.nodes.wire`;
  rclpy's message objects would cost ~95 us of every tick).
* The IMU callback converts and feeds the estimator.
* Each accepted ``/joint_states`` sample is a tick candidate.  If the latest
  IMU sample is older than it (robots and the bridge publish both with one
  stamp, joints first), the tick waits for the IMU sample with a stamp at or
  after the joints' and runs in the IMU callback; otherwise it runs at once.
  If a waiting tick's IMU never comes before the next joint sample, that next
  sample ticks at once with the latest IMU (counted as ``unpaired_imu``); if
  the IMU sample it waits for is rejected, the tick is dropped
  (``ticks_dropped_bad_imu``).  A
  candidate becomes a tick if its stamp is at least ``0.9 / control_rate``
  after the last tick's (the rate bound) and the latest IMU is fresh.
  The tick callback then runs the whole control path (sensor message in,
  effort command out) in this one callback.  The second message of a stamp
  is taken straight from its subscription queue when it is already there
  (:meth:`SensorInput._take_queued`): one executor pass per tick, not two.
* A watchdog timer on the *steady* clock (so it fires even when a simulated
  ``/clock`` stops) at ``control_rate``, but no faster than five checks per
  ``sensor_timeout`` (each check costs a pass of the executor, which the
  control path would wait for), declares STALE once either sensor has been
  silent for ``sensor_timeout`` and calls ``on_stale`` every period;
  the first good tick after that calls ``on_resume``.
* Timing: ticks whose stamps skip periods (``missed_periods``) and ticks that
  run late on the wall clock (``late_ticks``) are counted
  (``SensorInput._measure_timing``).
* A malformed message never raises out of a callback: it is counted
  (``malformed_joint_states``, ``malformed_imu``) and dropped; samples the
  estimator rejects are counted per reason (``rejected_<reason>``).
* Future stamps: each sample is checked against ``now`` of its stream's
  :class:`hip_reflex.estimation.stamp_reference.StampReference` on the node's ROS clock
  (sim time under ``use_sim_time``): the stream may not run ahead of the
  node's clock by more than ``EstimatorConfig.future_tolerance`` since its
  last accepted sample, whatever the offset between the robot's clock and
  the node's.  So one far-future stamp is rejected (``future_stamp``) instead
  of locking out every later sample as ``stale_stamp``.  Re-syncs after a real
  forward jump of the robot's time base are counted (``stamp_resyncs``).
"""

from dataclasses import dataclass
import time
from typing import Callable, Optional

from hip_reflex.estimation.estimator import EstimatedState
from hip_reflex.estimation.stamp_reference import StampReference
from hip_reflex.estimation.tick_period import TickPeriod
from hip_reflex.nodes import wire
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import InvalidHandle
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState

#: What reading a message may raise: the reader's WireFormatError (a ValueError) and
#: rclpy's RMWError (a RuntimeError) from the fallback's deserialization.
_UNREADABLE = (ValueError, TypeError, AttributeError, IndexError, RuntimeError)


@dataclass(frozen=True)
class Tick:
    """
    Everything one control tick needs.

    Attributes
    ----------
    stamp : float
        Stamp of the ``/joint_states`` message [s] (sim time with ``/clock``).
    estimate : hip_reflex.estimation.estimator.EstimatedState
        x, x_dot, theta, theta_dot, z, z_dot, q_hip, q_knee (conventions.md).

    """

    stamp: float
    estimate: EstimatedState


class SensorInput:
    """
    Subscribe the sensors of ``node`` and turn them into ticks.

    Parameters
    ----------
    node : rclpy.node.Node
        Owner of the subscriptions and the watchdog timer.
    estimator : hip_reflex.estimation.estimator.Estimator
        Validates and fuses the samples; replaced on a model change through
        :meth:`set_estimator`.
    tick_config : callable
        Returns the current :class:`hip_reflex.nodes.params.TickConfig`.
    diagnostics : DiagnosticsReporter
        Receives the counters.
    on_tick : callable
        ``on_tick(tick)``: the control path.
    on_stale : callable
        ``on_stale(silent_seconds)``: called every watchdog period while stale.
    on_resume : callable, optional
        Called on the first tick after a stale period.

    """

    def __init__(self, node, estimator, tick_config: Callable, diagnostics,
                 on_tick: Callable, on_stale: Callable, on_resume: Optional[Callable] = None):
        self._node = node
        self._estimator = estimator
        self._tick_config = tick_config
        self._diagnostics = diagnostics
        self._on_tick = on_tick
        self._on_stale = on_stale
        self._on_resume = on_resume
        self._imu_fresh = False
        self._waiting_stamp = None  # [s] joint tick waiting for its IMU sample
        now = time.monotonic()
        self._joint_arrival = now  # [s] steady clock
        self._imu_arrival = now
        self._last_tick_stamp = None
        self._last_tick_wall = None  # [s] steady clock of the last tick
        self._ticks = TickPeriod(1.0 / tick_config().control_rate)  # measured period
        self._ros_clock = node.get_clock()  # sim time under use_sim_time
        self._clock_reading = None  # (ROS time [s] or None,) of the current callback
        self._joint_reference = StampReference()
        self._imu_reference = StampReference()
        self.stale = False
        self.ticks = 0
        # No default QoS-event handlers: a best-effort volatile subscription cannot be
        # QoS-incompatible with a publisher, and each handler is one more waitable that
        # every pass of the executor builds into its wait set.
        self._joint_reader = wire.JointStateReader()
        self._joint_sub = node.create_subscription(
            JointState, 'joint_states', self._on_joint_state, qos_profile_sensor_data,
            event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False), raw=True)
        self._imu_sub = node.create_subscription(
            Imu, 'imu/data', self._on_imu, qos_profile_sensor_data,
            event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False), raw=True)
        self._watchdog = None
        self.restart_watchdog()

    @property
    def estimator(self):
        """Return the estimator in use (its counters are public)."""
        return self._estimator

    def set_estimator(self, estimator) -> None:
        """Use a new estimator (after a robot-model change)."""
        self._estimator = estimator
        self._joint_reference.reset()
        self._imu_reference.reset()

    def _clock_now(self):
        """
        Return the node's ROS time [s], or None before it is valid (sim time, no /clock).

        Read once per executor callback: the second sample of a tick, taken in
        the same callback, uses the same reading.  Read from the clock's handle
        (~1.5 us here): ``Clock.now()`` wraps the same reading in a ``Time``
        and costs ~8 us.
        """
        if self._clock_reading is None:
            handle = self._ros_clock.handle
            with handle:
                nanoseconds = handle.get_now().nanoseconds
            self._clock_reading = (nanoseconds * 1e-9 if nanoseconds > 0 else None,)
        return self._clock_reading[0]

    def restart_watchdog(self) -> None:
        """(Re)create the watchdog timer (period: see the module docstring)."""
        if self._watchdog is not None:
            self._node.destroy_timer(self._watchdog)
        config = self._tick_config()
        period = max(1.0 / config.control_rate, config.sensor_timeout / 5.0)  # [s]
        self._watchdog = self._node.create_timer(
            period, self._check_stale, clock=Clock(clock_type=ClockType.STEADY_TIME))

    # ------------------------------------------------------------------ callbacks
    def _on_imu(self, msg: bytes) -> None:
        """Executor callback of ``/imu/data`` (see :meth:`_take_queued`)."""
        self._clock_reading = None
        self._handle_imu(msg)
        if self._waiting_stamp is None:
            # IMU first (the bridge): its joint sample is usually queued already.
            self._take_queued(self._joint_sub, self._handle_joint_state)
        if self._waiting_stamp is not None:
            self._take_queued(self._imu_sub, self._handle_imu)

    def _on_joint_state(self, msg: bytes) -> None:
        """Executor callback of ``/joint_states`` (see :meth:`_take_queued`)."""
        self._clock_reading = None
        self._handle_joint_state(msg)
        if self._waiting_stamp is not None:
            # Joints first (ros2_control): the IMU sample of this stamp is usually in.
            self._take_queued(self._imu_sub, self._handle_imu)

    def _take_queued(self, subscription, handle, limit: int = 5) -> None:
        """
        Take messages already queued on ``subscription`` and handle them now.

        The tick of one stamp needs both sensor messages.  Going back to the
        executor for the second one costs a full pass of rclpy's
        SingleThreadedExecutor (the wait set of all four nodes, ~0.15 ms here,
        and a second pass for its guard condition), so the second message is
        taken here if it has arrived, in arrival order, exactly as the
        executor would hand it over.  Stops when the tick no longer waits, the
        queue is empty, or after ``limit`` messages (the queue depth).
        """
        for _ in range(limit):
            try:
                with subscription.handle:
                    taken = subscription.handle.take_message(subscription.msg_type,
                                                             subscription.raw)
            except InvalidHandle:  # destroyed at shutdown
                return
            if taken is None:
                return
            handle(taken[0])
            if self._waiting_stamp is None or handle == self._handle_joint_state:
                return

    def _handle_imu(self, msg: bytes) -> None:
        try:
            sample = wire.imu_sample_from_bytes(msg)
        except _UNREADABLE as exc:
            self._diagnostics.count('malformed_imu')
            self._node.get_logger().warning(f'dropped a malformed /imu/data: {exc}',
                                            throttle_duration_sec=5.0)
            return
        clock = self._clock_now()
        reference = self._imu_reference
        if not self._estimator.update_imu(sample, now=reference.now(clock)):
            if self._estimator.last_rejection == 'wrong_frame':
                self._node.get_logger().warning(
                    f'dropped /imu/data in frame {sample.frame_id!r}: imu.frame_id is '
                    f'{self._estimator.config.imu_frame_id!r} (set it, or its mounting_rpy, '
                    'to the IMU on this robot)', throttle_duration_sec=5.0)
            self._rejected(reference)
            if self._waiting_stamp is not None:  # the waiting tick's IMU sample is bad
                self._waiting_stamp = None
                self._diagnostics.count('ticks_dropped_bad_imu')
            return
        self._accepted(reference, sample.stamp, clock)
        self._imu_arrival = time.monotonic()
        self._imu_fresh = True
        waiting = self._waiting_stamp
        if waiting is not None and sample.stamp >= waiting:
            self._waiting_stamp = None  # the IMU sample of the waiting joint tick is in
            self._fire(waiting)

    def _handle_joint_state(self, msg: bytes) -> None:
        arrival = time.monotonic()
        try:
            sample = wire.joint_sample_from_bytes(msg, self._joint_reader)
        except _UNREADABLE as exc:
            self._diagnostics.count('malformed_joint_states')
            self._node.get_logger().warning(f'dropped a malformed /joint_states: {exc}',
                                            throttle_duration_sec=5.0)
            return
        clock = self._clock_now()
        reference = self._joint_reference
        if not self._estimator.update_joints(sample, now=reference.now(clock)):
            self._rejected(reference)
            return
        self._accepted(reference, sample.stamp, clock)
        self._joint_arrival = arrival
        stamp = sample.stamp
        imu_stamp = self._estimator.last_imu_stamp
        if self._waiting_stamp is None and imu_stamp is not None and imu_stamp < stamp:
            # The IMU sample of this stamp is not in yet (a robot or bridge publishes
            # both with one stamp, joints first): tick when it arrives.
            self._waiting_stamp = stamp
            return
        if self._waiting_stamp is not None:
            self._diagnostics.count('unpaired_imu')  # IMU stamps do not match: no waiting
        self._waiting_stamp = None
        self._fire(stamp)

    def _fire(self, stamp: float) -> None:
        """Run the tick of the joint sample stamped ``stamp`` if it may run."""
        config = self._tick_config()
        estimate = self._estimator.state
        if estimate is None or not self._imu_fresh \
                or time.monotonic() - self._imu_arrival > config.sensor_timeout:
            return  # no fresh IMU: the watchdog reports STALE
        if self._last_tick_stamp is not None \
                and 0.0 <= stamp - self._last_tick_stamp < config.min_tick_interval:
            self._diagnostics.count('skipped_rate_bound')
            return
        self._measure_timing(stamp, time.monotonic())
        self._last_tick_stamp = stamp
        self.ticks += 1
        if self.stale:
            self.stale = False
            if self._on_resume is not None:
                self._on_resume()
        self._on_tick(Tick(stamp, estimate))

    def _measure_timing(self, stamp: float, wall: float) -> None:
        """
        Count missed periods (stamp gaps) and late ticks (wall-clock gaps).

        The period is measured (:class:`hip_reflex.estimation.tick_period.TickPeriod`,
        ``1 / control_rate`` until measured).  A tick whose stamp follows the
        last tick's by more than 1.5 periods missed ``round(gap / period) - 1``
        periods (samples never ticked on: dropped by the best-effort queue or
        skipped while this process was busy); a tick that runs more than 1.5
        periods of wall time after the last one is late (meaningful in real
        time; a lockstep simulator's wall time has no such meaning).  Reported
        as ``missed_periods``, ``late_ticks`` and ``tick_period_s``.
        """
        missed = self._ticks.tick(stamp)
        if missed:
            self._diagnostics.count('missed_periods', missed)
        last_wall, self._last_tick_wall = self._last_tick_wall, wall
        period = self._ticks.period
        if last_wall is not None and wall - last_wall > TickPeriod.GAP * period:
            self._diagnostics.count('late_ticks')
        self._diagnostics.values['tick_period_s'] = f'{period:.6g}'

    def _accepted(self, reference, stamp: float, clock) -> None:
        resyncs = reference.resyncs
        reference.accepted(stamp, clock)
        if reference.resyncs != resyncs:
            self._diagnostics.count('stamp_resyncs')
            self._node.get_logger().warning(
                f'sensor stamps jumped ahead of the clock: re-synced at {stamp:.6f} s')

    def _rejected(self, reference) -> None:
        if reference.rejected(self._estimator.last_rejection):
            # Stamps behind the last accepted one, again and again: that one was bad or
            # the sender's time went back.  Forget the last samples, take the next as new.
            self._estimator.reset()
            self._joint_reference.reset()
            self._imu_reference.reset()
            self._waiting_stamp = None
            self._last_tick_stamp = None
            self._diagnostics.count('stamp_resyncs')
            self._node.get_logger().warning('sensor stamps went back: estimator reset')
        self._report_rejections()

    def _report_rejections(self) -> None:
        counts = self._estimator.rejection_counts()
        self._diagnostics.update(**{f'rejected_{k}': v for k, v in counts.items() if v})

    def _check_stale(self) -> None:
        now = time.monotonic()
        silent = max(now - self._joint_arrival, now - self._imu_arrival)
        if silent > self._tick_config().sensor_timeout:
            self.stale = True
            self._on_stale(silent)
