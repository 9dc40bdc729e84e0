"""
The ``markers`` MarkerArray: the scene (ROS-free) and ``reflex_node`` publishing it over DDS.

Expected values are computed here independently: the link end points by the
planar forward kinematics written out below (conventions.md: a link of
length l at absolute angle phi goes down by (-l sin phi, -l cos phi)), the
capture point from omega = sqrt(g / z0), the CoM from the estimator under test
and from the state fed.  The markers come from a timer, never from the
control tick: ticks fed as fast as possible produce no more marker messages
than the timer's rate allows.
"""

import math
import time

from hip_reflex.control.command import Command, Mode
from hip_reflex.control.scene import (HIP_HALF_WIDTH, link_segments, primitive_text, scene,
                                      SceneError, TRUNK_HEIGHT)
from hip_reflex.estimation.samples import EstimatedState
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.planning.primitives import Primitive
import pytest

MODEL = RobotModel()


def forward_kinematics(model, theta, q_hip, q_knee):
    """Return (trunk bottom, trunk top, hip, knee, foot centre) as (x, z), foot contact at 0."""
    l1, l2, r = model.thigh_length, model.shank_length, model.foot_radius
    phi1, phi2 = theta + q_hip, theta + q_hip + q_knee
    foot = (0.0, r)
    knee = (foot[0] + l2 * math.sin(phi2), foot[1] + l2 * math.cos(phi2))
    hip = (knee[0] + l1 * math.sin(phi1), knee[1] + l1 * math.cos(phi1))
    half = 0.5 * TRUNK_HEIGHT
    bottom = (hip[0] - half * math.sin(theta), hip[1] - half * math.cos(theta))
    top = (hip[0] + half * math.sin(theta), hip[1] + half * math.cos(theta))
    return bottom, top, hip, knee, foot


def expected_links(model, theta, q_hip, q_knee):
    bottom, top, hip, knee, foot = forward_kinematics(model, theta, q_hip, q_knee)
    points = [(bottom[0], 0.0, bottom[1]), (top[0], 0.0, top[1])]
    for y in (HIP_HALF_WIDTH, -HIP_HALF_WIDTH):
        points += [(hip[0], y, hip[1]), (knee[0], y, knee[1]), (knee[0], y, knee[1]),
                   (foot[0], y, foot[1])]
    return points


def assert_points(got, expected, tol=1e-12):
    assert len(got) == len(expected)
    for a, b in zip(got, expected):
        assert a == pytest.approx(b, abs=tol)


# ----------------------------------------------------------------- ROS-free scene
@pytest.mark.parametrize('theta, q_hip, q_knee', [(0.0, -0.4, 0.8), (0.3, -0.9, 1.1),
                                                  (-0.2, 0.1, 0.4)])
def test_links_are_the_forward_kinematics(theta, q_hip, q_knee):
    assert_points(link_segments(MODEL, theta, q_hip, q_knee),
                  expected_links(MODEL, theta, q_hip, q_knee))


def test_scene_shapes_com_capture_point_push_and_text():
    omega = math.sqrt(9.81 / 0.4)
    estimate = EstimatedState(stamp=2.0, x=0.01, x_dot=0.2, theta=0.1, theta_dot=0.0, z=0.39,
                              z_dot=0.0, q_hip=-0.5, q_knee=0.8)
    shapes = {s.name: s for s in scene(MODEL, omega, estimate)}
    assert set(shapes) == {'links', 'com', 'capture_point', 'primitive'}  # no push yet
    assert shapes['com'].points == ((0.01, 0.0, 0.39),)
    assert shapes['capture_point'].points[0] == pytest.approx((0.01 + 0.2 / omega, 0.0, 0.0))
    assert shapes['primitive'].text == 'waiting for sensors'

    class Report:  # the classifier's report: what the scene reads of it
        stamp, s0, case = 1.5, 0.25, 2

    primitive = Primitive('STB', 1, 0.4, 0.25, 0.75, 20.0)
    for elapsed, phase in ((0.05, 1), (0.2, 2), (0.35, 3)):
        command = Command(1.5 + elapsed, Mode.PRIMITIVE, 20.0, (0.0,) * 4, 'push',
                          primitive=primitive, primitive_start=1.5)
        shapes = {s.name: s for s in scene(MODEL, omega, estimate, command, Report)}
        assert shapes['primitive'].text == \
            f'case 2 STB T=0.400 s a=0.250 b=0.750 phase {phase}'
        # The arrow ends at the CoM, along the push, |S0| m per m/s long.
        assert shapes['push'].kind == 'arrow'
        assert_points(shapes['push'].points, [(0.01 - 0.25, 0.0, 0.39), (0.01, 0.0, 0.39)])
    late = EstimatedState(stamp=2.6, x=0.0, x_dot=0.0, theta=0.0, theta_dot=0.0, z=0.4,
                          z_dot=0.0, q_hip=-0.5, q_knee=0.8)
    standing = Command(2.6, Mode.STANDING, 0.0, (0.0,) * 4, 'lqr')
    shapes = {s.name: s for s in scene(MODEL, omega, late, standing, Report)}
    assert 'push' not in shapes and shapes['primitive'].text == 'LQR'
    assert primitive_text(Command(0.0, Mode.UNRECOVERABLE, 0.0, (0.0,) * 4, 'x')) == \
        'best effort: step required'


def test_a_bad_estimate_or_omega_is_refused_by_name():
    bad = EstimatedState(stamp=0.0, x=math.nan, x_dot=0.0, theta=0.0, theta_dot=0.0, z=0.4,
                         z_dot=0.0)
    with pytest.raises(SceneError, match='estimate must be finite'):
        scene(MODEL, 5.0, bad)
    good = EstimatedState(stamp=0.0, x=0.0, x_dot=0.0, theta=0.0, theta_dot=0.0, z=0.4,
                          z_dot=0.0, q_hip=-0.5, q_knee=0.8)
    with pytest.raises(SceneError, match='omega must be finite and > 0, got -1.0'):
        scene(MODEL, -1.0, good)


# ------------------------------------------------------------------ live over DDS
rclpy = pytest.importorskip('rclpy')


@pytest.fixture(scope='module')
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


RATE = 200.0
MARKER_RATE = 20.0
NOMINAL = {'controller': 'open_loop', 'torque_headroom': 1.0, 'theta_max': 0.0, 'mu': 0.0,
           'lipfm.mass_scale': 1.0, 'lipfm.com_height_scale': 1.0, 'lipfm.inertia_scale': 1.0,
           'adaptation.enabled': False}


def test_reflex_node_publishes_the_markers_of_its_estimate_and_push(ros):
    from hip_reflex.nodes.reflex_node import ReflexNode
    from hip_reflex.nodes.synthetic import leg_state_for
    from rclpy.parameter import Parameter
    from test_nodes_harness import Harness
    from visualization_msgs.msg import Marker, MarkerArray
    values = {'control_rate': RATE, 'sensor_timeout': 5.0, 'markers.rate_hz': MARKER_RATE,
              'markers.frame_id': 'foot', **NOMINAL}
    reflex = ReflexNode(parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    h = Harness(reflex.parameters.config.model, reflex.nodes(),
                lambda: reflex.sensor_input.estimator)
    received = []
    h.node.create_subscription(MarkerArray, '/markers', received.append, 10)
    try:
        assert h.spin_until(lambda: reflex.markers._publisher.get_subscription_count() > 0,
                            10.0)
        state = {'x': 0.002, 'theta': 0.05}  # below the detector's triggers
        for k in range(5):
            h.tick(k / RATE, **state)
        estimate = reflex.sensor_input.estimator.state
        received.clear()
        assert h.spin_until(lambda: len(received) >= 2, 5.0), 'no markers'
        markers = {m.ns: m for m in received[-1].markers}
        assert set(markers) == {'links', 'com', 'capture_point', 'push', 'primitive'}
        assert all(m.header.frame_id == 'foot' for m in markers.values())
        stamp = markers['com'].header.stamp
        assert stamp.sec + 1e-9 * stamp.nanosec == pytest.approx(4 / RATE, abs=1e-9)
        links = markers['links']
        assert links.type == Marker.LINE_LIST and links.action == Marker.ADD
        q_hip, q_knee, _, _ = leg_state_for(h.model, state['x'], state['theta'])
        assert_points([(p.x, p.y, p.z) for p in links.points],
                      expected_links(h.model, state['theta'], q_hip, q_knee), tol=1e-9)
        com = markers['com'].pose.position
        assert markers['com'].type == Marker.SPHERE
        assert (com.x, com.z) == pytest.approx((estimate.x, estimate.z), abs=1e-12)
        assert (com.x, com.z) == pytest.approx((state['x'], h.model.com_height), abs=1e-9)
        omega = math.sqrt(h.model.gravity / 0.4)
        assert markers['capture_point'].pose.position.x == pytest.approx(
            estimate.x + estimate.x_dot / omega, abs=1e-12)
        assert markers['push'].action == Marker.DELETE  # no push yet
        assert markers['primitive'].type == Marker.TEXT_VIEW_FACING
        assert markers['primitive'].text == 'LQR'
        # The paper's STB push: an arrow into the CoM and the primitive's text.
        push = {'x': 0.005, 'x_dot': 0.2}
        h.tick(5 / RATE, **push)
        h.tick(6 / RATE, **push)
        received.clear()
        assert h.spin_until(lambda: received and received[-1].markers[3].action == Marker.ADD,
                            5.0), 'no push arrow'
        markers = {m.ns: m for m in received[-1].markers}
        arrow = markers['push']
        s0 = omega * push['x'] + push['x_dot']
        assert arrow.type == Marker.ARROW
        (tail, head) = [(p.x, p.z) for p in arrow.points]
        assert head == pytest.approx((push['x'], h.model.com_height), abs=1e-9)
        assert tail == pytest.approx((push['x'] - s0, h.model.com_height), abs=1e-9)
        text = markers['primitive'].text
        assert text.startswith('case 2 STB T=') and text.endswith('phase 1'), text
        # Ticks as fast as they come: the markers keep the timer's rate, not the tick's.
        published, started, ticks = reflex.markers.published, time.monotonic(), 0
        for k in range(7, 107):
            h.tick(k / RATE, **push)
            ticks += 1
        elapsed = time.monotonic() - started
        sent = reflex.markers.published - published
        assert sent <= MARKER_RATE * elapsed + 2, (sent, ticks, elapsed)
        assert ticks == 100 and sent < ticks
    finally:
        h.close()
        for node in reflex.nodes():
            node.destroy_node()


def test_markers_follow_the_namespace_and_rate_zero_disables_them(ros):
    from hip_reflex.nodes.reflex_node import ReflexNode
    from rclpy.parameter import Parameter
    reflex = ReflexNode(namespace='robot1')
    off = ReflexNode(namespace='robot2', parameter_overrides=[Parameter('markers.rate_hz',
                                                                        value=0.0)])
    try:
        assert reflex.markers._publisher.topic_name == '/robot1/markers'
        assert reflex.markers.rate_hz == 20.0 and reflex.markers.frame_id == 'world'
        assert off.markers._publisher is None and off.markers.publish() is None
        assert '/robot2/markers' not in dict(off.get_topic_names_and_types())
        # A change applies at once, is validated, and leaves the reflex's state alone.
        estimator, config = reflex.sensor_input.estimator, reflex.parameters.config
        (result,) = reflex.set_parameters([Parameter('markers.rate_hz', value=-1.0)])
        assert not result.successful and 'markers.rate_hz' in result.reason
        assert reflex.markers.rate_hz == 20.0
        assert reflex.set_parameters([Parameter('markers.rate_hz', value=0.0)])[0].successful
        assert reflex.markers._timer is None and reflex.markers.publish() is None
        assert reflex.set_parameters([Parameter('markers.rate_hz', value=50.0),
                                      Parameter('markers.frame_id', value='odom')])[0].successful
        assert reflex.markers._timer.timer_period_ns == 20_000_000
        assert reflex.markers.frame_id == 'odom'
        assert reflex.sensor_input.estimator is estimator
        assert reflex.parameters.config is config
    finally:
        for node in reflex.nodes() + off.nodes():
            node.destroy_node()
