"""
reflex_node pairs the joint and IMU messages of one stamp, in either order.

The feeder publishes both messages of a tick back to back (no spinning in
between, as a robot does), joints first (ros2_control) or IMU first (the
bridge), with a trunk pitch rate that differs per tick.  Each tick must get
exactly one command, and the state of the tick (``~/state``) must carry the
pitch rate of the IMU sample with the tick's own stamp, also when the sensor
input takes the second message straight from its subscription queue.
ROS_DOMAIN_ID comes from the environment; every wait is bounded; nothing
asserts on timing.
"""

from hip_reflex.nodes.layouts import read_labelled, STATE_LABELS
from hip_reflex.nodes.reflex_node import ReflexNode
from hip_reflex.nodes.synthetic import sensor_messages
import pytest
import rclpy
from rclpy.parameter import Parameter
from test_nodes_harness import Harness

pytestmark = pytest.mark.ros

DT = 0.005  # [s] stamp spacing (control_rate 200 Hz)
TICKS = 12


@pytest.fixture(scope='module')
def rig():
    rclpy.init()
    reflex = ReflexNode(parameter_overrides=[Parameter('control_rate', value=200.0),
                                             Parameter('sensor_timeout', value=5.0),
                                             Parameter('enabled', value=False)])
    h = Harness(reflex.parameters.config.model, reflex.nodes(),
                lambda: reflex.sensor_input.estimator)
    yield reflex, h
    h.close()
    for node in reflex.nodes():
        node.destroy_node()
    rclpy.shutdown()


@pytest.mark.parametrize('joints_first, start', [(True, 10.0), (False, 20.0)])
def test_each_tick_uses_the_imu_sample_of_its_stamp(rig, joints_first, start):
    reflex, h = rig
    for k in range(3):  # warm-up: every output matched
        assert len(h.tick(start - 1.0 + k * DT)) == 1
    assert h.spin_until(lambda: len(h.states) >= 3, 3.0)
    h.spin_for(0.05)
    rates = {}
    for k in range(TICKS):
        stamp = round(start + k * DT, 6)
        rates[stamp] = 0.01 * (k % 5)  # [rad/s], distinct from the neighbours
        joints, imu = sensor_messages(h.model, stamp, theta_dot=rates[stamp])
        before, seen = len(h.commands), len(h.states)
        first, second = (joints, imu) if joints_first else (imu, joints)
        (h.joint_pub if first is joints else h.imu_pub).publish(first)
        (h.joint_pub if second is joints else h.imu_pub).publish(second)
        assert h.spin_until(lambda: len(h.commands) > before and len(h.states) > seen, 3.0), \
            (k, len(h.commands) - before, len(h.states) - seen, reflex.sensor_input.ticks)
        h.spin_for(0.01)
        assert len(h.commands) == before + 1, f'tick {k}: {len(h.commands) - before} commands'
        state = read_labelled(h.states[-1], STATE_LABELS)
        assert state['stamp [s]'] == pytest.approx(stamp, abs=1e-9)
        assert state['theta_dot [rad/s]'] == pytest.approx(rates[stamp], abs=1e-9)
    assert reflex.commands_per_tick_violations == 0
    assert reflex.diagnostics.counters['ticks_dropped_bad_imu'] == 0
