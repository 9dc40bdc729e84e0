"""
reflex_node and the robot's clock (docs/nodes.md, "Stamps and the node's clock").

Over real DDS with the feeder of ``test_nodes_harness``: stamps far ahead of
the node's clock (an unsynchronised robot) are served; after the robot's
time goes back (a restarted simulation) the node re-syncs within a few
samples instead of rejecting every sample as stale.  ROS_DOMAIN_ID comes
from the environment; every wait is bounded; nothing asserts on timing.
"""

from hip_reflex.estimation.stamp_reference import StampReference
from hip_reflex.nodes.reflex_node import ReflexNode
import pytest
import rclpy
from rclpy.parameter import Parameter
from test_nodes_harness import Harness

pytestmark = pytest.mark.ros

DT = 0.005  # [s] stamp spacing (control_rate 200 Hz)


@pytest.fixture()
def rig():
    rclpy.init()
    reflex = ReflexNode(parameter_overrides=[Parameter('control_rate', value=200.0),
                                             Parameter('sensor_timeout', value=5.0)])
    h = Harness(reflex.parameters.config.model, reflex.nodes(),
                lambda: reflex.sensor_input.estimator)
    yield reflex, h
    h.close()
    for node in reflex.nodes():
        node.destroy_node()
    rclpy.shutdown()


def test_stamps_far_ahead_of_the_node_clock_are_served(rig):
    reflex, h = rig
    ahead = reflex.get_clock().now().nanoseconds * 1e-9 + 1.0e5  # [s] robot clock, +28 h
    out = [len(h.tick(ahead + k * DT)) for k in range(5)]
    assert out == [1] * 5
    assert reflex.sensor_input.estimator.rejected == 0


def test_after_the_robot_time_goes_back_the_node_resyncs(rig):
    reflex, h = rig
    for k in range(3):
        assert len(h.tick(100.0 + k * DT)) == 1
    restart = StampReference().resync_after  # stale samples in a row before the reset
    out = [len(h.tick(1.0 + k * DT, expect_command=k > restart)) for k in range(restart + 4)]
    assert out[:restart] == [0] * restart, out  # stale: rejected
    assert out[restart + 1:] == [1] * 3, out  # re-synced: commanding again
    est = reflex.sensor_input.estimator
    assert est.rejection_counts()['stale_stamp'] >= restart
    assert reflex.diagnostics.counters['stamp_resyncs'] >= 1


def test_a_real_forward_jump_beyond_the_tolerance_resyncs(rig):
    reflex, h = rig
    assert len(h.tick(1.0)) == 1
    jump = 1.0 + 2.0e5  # [s] beyond STREAM_TOLERANCE: e.g. the robot's first NTP sync
    restart = StampReference().resync_after
    out = [len(h.tick(jump + k * DT, expect_command=k >= restart))
           for k in range(restart + 3)]
    assert out[:restart] == [0] * restart, out
    assert out[restart:] == [1] * 3, out
    assert reflex.sensor_input.estimator.rejection_counts()['future_stamp'] >= restart


def test_stamp_gaps_count_as_missed_periods(rig):
    reflex, h = rig
    for k in range(4):
        assert len(h.tick(10.0 + k * DT)) == 1
    assert reflex.diagnostics.counters['missed_periods'] == 0
    # The next sample comes four periods after the last: three were never ticked on.
    assert len(h.tick(10.0 + 7 * DT)) == 1
    assert reflex.diagnostics.counters['missed_periods'] == 3
    assert float(reflex.diagnostics.values['tick_period_s']) == pytest.approx(DT, rel=1e-6)
