"""
Parameters: config/reflex.yaml matches the declarations and is validated at start-up.

Every key of the YAML is a parameter the named node declares, of the same
type (floats written with a decimal point); starting the nodes with the file
gives them its values; a file with a bad value is refused at start-up with a
reason naming the parameter (the on-set callback runs before declaration).
The defaults are the no-ROS runner's closed-loop reflex (identified LIPFM,
tuned LQR); ``controller`` is validated and a change waits for the end of the
running primitive.
"""

from contextlib import contextmanager
from pathlib import Path

from hip_reflex.control.control_defaults import IDENTIFIED, TUNED_Q, TUNED_R
from hip_reflex.eval.evaluation import controller_config
from hip_reflex.nodes.classifier_node import CLASSIFIER_SPECS
from hip_reflex.nodes.generator_node import GENERATOR_SPECS
from hip_reflex.nodes.lqr_node import LQR_SPECS
from hip_reflex.nodes.params import ParamSpec
from hip_reflex.nodes.reflex_node import ReflexNode
from hip_reflex.nodes.shared import SHARED_SPECS
from hip_reflex.param_spec import dotted_parameters
import numpy as np
import pytest
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.parameter import Parameter
from scipy.linalg import solve_continuous_are
from test_nodes_harness import Harness
import yaml

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[1]
YAML = REPO / 'config' / 'reflex.yaml'
NODE_SPECS = {'/**': SHARED_SPECS, '/**/disturbance_classifier': CLASSIFIER_SPECS,
              '/**/primitive_generator': GENERATOR_SPECS, '/**/lqr_fallback': LQR_SPECS}


def sections():
    """Return {section: {parameter: value}} of config/reflex.yaml."""
    data = yaml.safe_load(YAML.read_text())
    return {name: dotted_parameters(body['ros__parameters']) for name, body in data.items()}


def test_every_yaml_key_is_declared_with_its_type_and_is_valid():
    found = sections()
    assert set(found) == set(NODE_SPECS)
    for section, values in found.items():
        specs = {s.name: s for s in NODE_SPECS[section]}
        for name, value in values.items():
            assert name in specs, f'{section}: {name} is not a parameter of that node'
            spec: ParamSpec = specs[name]
            assert type(value) is type(spec.default), \
                f'{section}: {name} = {value!r} is a {type(value).__name__}, ' \
                f'declared {type(spec.default).__name__} (floats need a decimal point)'
            spec.check(value)
    assert set(found['/**']) == {s.name for s in SHARED_SPECS}  # the whole robot model


def test_the_yaml_holds_the_declared_defaults():
    """config/reflex.yaml is the deployed configuration: each value is the declared default."""
    for section, values in sections().items():
        specs = {s.name: s for s in NODE_SPECS[section]}
        differ = {name: (value, specs[name].default) for name, value in values.items()
                  if value != specs[name].default}
        assert differ == {}, f'{section}: YAML value vs declared default {differ}'


def test_under_a_namespace_the_yaml_matches_and_the_topics_are_the_robots(tmp_path):
    """A robot in /robot1: its sections apply, and its topics are /robot1/...."""
    path = tmp_path / 'reflex.yaml'
    path.write_text(YAML.read_text().replace('controller: closed_loop', 'controller: pratt'))
    context = rclpy.Context()
    rclpy.init(args=['--ros-args', '--params-file', str(path)], context=context)
    try:
        reflex = ReflexNode(context=context, namespace='robot1')
        try:
            assert reflex.generator.get_fully_qualified_name() == '/robot1/primitive_generator'
            assert reflex.generator.get_parameter('controller').value == 'pratt'
            topics = {reflex.sensor_input._joint_sub.topic_name,
                      reflex.sensor_input._imu_sub.topic_name,
                      reflex.lqr.command._publisher.topic_name,
                      reflex.generator.command._publisher.topic_name}
            assert topics == {'/robot1/joint_states', '/robot1/imu/data',
                              '/robot1/effort_controller/commands'}
        finally:
            for node in reflex.nodes():
                node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_nodes_started_with_the_yaml_get_its_values(tmp_path):
    values = sections()
    changed = YAML.read_text().replace('tau_max: 20.0', 'tau_max: 16.0').replace(
        's_trigger: 0.03', 's_trigger: 0.04')
    path = tmp_path / 'reflex.yaml'
    path.write_text(changed)
    context = rclpy.Context()
    rclpy.init(args=['--ros-args', '--params-file', str(path)], context=context)
    try:
        reflex = ReflexNode(context=context)
        try:
            for node in reflex.nodes():
                assert node.get_parameter('tau_max').value == 16.0
            assert reflex.classifier.get_parameter('detection.s_trigger').value == 0.04
            assert reflex.classifier.config.detector.s_trigger == 0.04
            assert list(reflex.lqr.get_parameter('q').value) == values['/**/lqr_fallback']['q']
            assert reflex.lqr.config.shared.lipfm.tau_max == 16.0
        finally:
            for node in reflex.nodes():
                node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


@pytest.mark.parametrize('old, new, name', [
    ('tau_max: 20.0', 'tau_max: -1.0', 'tau_max'),
    ('s_clear: 0.01', 's_clear: 0.5', 'detection.s_clear'),
    ('r: 1.0', 'r: 0.0', 'r'),
    ('controller: closed_loop', 'controller: fastest', 'controller'),
    ('com_height: 0.4', 'com_height: 0.6', 'com_height'),
])
def test_a_bad_yaml_value_is_refused_at_start_up(tmp_path, old, new, name):
    text = YAML.read_text()
    assert old in text
    path = tmp_path / 'bad.yaml'
    path.write_text(text.replace(old, new))
    context = rclpy.Context()
    rclpy.init(args=['--ros-args', '--params-file', str(path)], context=context)
    try:
        with pytest.raises((InvalidParameterValueException, ValueError), match=name):
            ReflexNode(context=context)
    finally:
        rclpy.shutdown(context=context)


def controlled_reflex(**overrides):
    """Return a ReflexNode with overrides (long sensor timeout, 200 Hz)."""
    values = {'control_rate': 200.0, 'sensor_timeout': 5.0, **overrides}
    return ReflexNode(parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])


@contextmanager
def reflex_rig(**overrides):
    """Yield ``(reflex, harness)``: a controlled ReflexNode fed by a Harness; both torn down."""
    reflex = controlled_reflex(**overrides)
    harness = Harness(reflex.parameters.config.model, reflex.nodes(),
                      lambda: reflex.sensor_input.estimator)
    try:
        yield reflex, harness
    finally:
        harness.close()
        for node in reflex.nodes():
            node.destroy_node()


@pytest.fixture
def ros_context():
    rclpy.init()
    yield
    rclpy.shutdown()


def test_defaults_are_the_closed_loop_reflex_of_the_no_ros_runner(ros_context):
    reflex = controlled_reflex()
    try:
        lipfm = reflex.lqr.config.shared.lipfm
        # The robot model's LIPFM scaled by the identified factors: the identified model.
        assert (lipfm.mass, lipfm.com_height, lipfm.inertia) == (
            IDENTIFIED.mass, IDENTIFIED.com_height, IDENTIFIED.inertia)
        assert (lipfm.mass, lipfm.com_height, lipfm.inertia) == pytest.approx(
            (22.0397, 0.40993, 1.6119), rel=1e-7)  # scripts/identify_sim.py's numbers
        # K from scipy's Riccati solver on the identified LIPFM with the tuned Q, R.
        a = np.array([[0, 1, 0, 0], [lipfm.omega ** 2, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]],
                     float)
        b = np.array([[0.0], [-1.0 / (lipfm.mass * lipfm.com_height)], [0.0],
                      [1.0 / lipfm.inertia]])
        p = solve_continuous_are(a, b, np.diag(TUNED_Q), np.array([[TUNED_R]]))
        assert np.array(reflex.lqr.config.gain) == pytest.approx((b.T @ p / TUNED_R)[0],
                                                                 rel=1e-9)
        # The generator's Commander is the no-ROS runner's closed-loop controller.
        expected = controller_config('closed_loop', lqr_gain=reflex.lqr.config.gain,
                                     control_period=1.0 / 200.0, sensor_timeout=5.0)
        reflex.generator.link_lqr(lambda: reflex.lqr.config)
        commander = reflex.generator._commander_for_tick()
        assert commander._config == expected
        assert commander._params == lipfm
    finally:
        for node in reflex.nodes():
            node.destroy_node()


def test_controller_is_validated_and_enabled_false_means_lqr(ros_context):
    reflex = controlled_reflex()
    try:
        generator = reflex.generator
        result = generator.set_parameters([Parameter('controller', value='fastest')])[0]
        assert not result.successful
        assert 'controller' in result.reason and 'fastest' in result.reason
        assert generator.config.controller == 'closed_loop'
        result = generator.set_parameters([Parameter('closed_loop.reenter_s', value=0.01)])[0]
        assert not result.successful and 'closed_loop.reenter_s' in result.reason
        assert generator.config.commander.closed_loop.reenter_s == 0.1
        for value in ('open_loop', 'pratt', 'tracking', 'replan', 'lqr'):
            assert generator.set_parameters([Parameter('controller', value=value)])[0].successful
            assert generator.config.commander.controller == value
        assert generator.set_parameters([Parameter('controller', value='closed_loop')])[0] \
            .successful
        assert generator.set_parameters([Parameter('enabled', value=False)])[0].successful
        assert generator.config.controller == 'lqr'
    finally:
        for node in reflex.nodes():
            node.destroy_node()


def test_a_controller_change_takes_effect_between_pushes(ros_context):
    # The harness sets states (no response to the torque): identification off.
    with reflex_rig(**{'adaptation.enabled': False}) as (reflex, harness):
        reflex.tick_log = []
        for k in range(3):
            harness.tick(k * 0.005)
        for k in range(3, 6):  # an STB push: the closed-loop follower commands
            harness.tick(k * 0.005, x=0.005, x_dot=0.2)
        assert [t[1] for t in reflex.tick_log] == ['lqr'] * 3 + ['primitive'] * 3
        assert reflex.generator.set_parameters([Parameter('controller', value='lqr')])[0] \
            .successful
        harness.tick(6 * 0.005, x=0.005, x_dot=0.2)  # mid-primitive: the follower stays
        assert reflex.tick_log[-1][1] == 'primitive'
        reflex.generator.cancel('test: the push is over')
        harness.tick(7 * 0.005)
        assert reflex.tick_log[-1][1] == 'lqr'
        assert reflex.generator._commander._config.controller == 'lqr'  # rebuilt
        assert reflex.commands_per_tick_violations == 0


# --------------------------------------------------------------------------- adaptation
def feed_identifier(identifier, ratio_a, ratio_c):
    """Give the identifier the response of a robot off by these ratios (test_adaptation)."""
    from test_adaptation import A0, C0, plant_log, W0
    for stamp, state, tau in plant_log(ratio_a * A0, ratio_c * C0, W0):
        identifier.update(stamp + 100.0, state, tau)  # the harness then ticks at older stamps


def test_composed_lqr_commands_with_the_gain_redesigned_for_the_identified_model(ros_context):
    with reflex_rig() as (reflex, harness):
        harness.tick(0.0)
        commander = reflex.generator._commander_for_tick()
        assert commander.identifier is reflex.generator.identifier is not None
        assert reflex.generator.adapted_gain() is None  # nothing identified yet
        feed_identifier(commander.identifier, 1.25, 0.85)  # beyond the tolerance
        commander._adapt()
        gain = reflex.generator.adapted_gain()
        assert gain is not None and not commander.model_trusted
        q, r = reflex.lqr.config.q, reflex.lqr.config.r
        from hip_reflex.control.control_defaults import lqr_gain
        assert gain == pytest.approx(lqr_gain(commander.params, q, r))
        assert gain[0] != pytest.approx(reflex.lqr.config.gain[0], rel=1e-3)
        out = harness.tick(0.005, x=0.002)
        assert len(out) == 1
        est = reflex.sensor_input.estimator.state
        tau = -(gain[0] * est.x + gain[1] * est.x_dot + gain[2] * est.theta
                + gain[3] * est.theta_dot)
        assert -2.0 * out[0][0] == pytest.approx(tau, abs=1e-6)
        diag_values = reflex.generator.diagnostics.values
        assert 'identified_torque_gain_ratio' in diag_values


def test_model_off_closes_the_gate_with_a_warning_and_a_new_model_resets_it(ros_context):
    from hip_reflex.nodes import diagnostics as diag
    with reflex_rig() as (reflex, harness):
        harness.tick(0.0)
        generator = reflex.generator
        commander = generator._commander_for_tick()
        feed_identifier(generator.identifier, 0.8, 1.0)
        commander._adapt()  # what the Commander's tick does after a fitted window
        harness.tick(0.005)
        assert generator._commander_for_tick() is commander and not commander.model_trusted
        assert generator.diagnostics.level == diag.WARN
        assert 'primitives disabled' in generator.diagnostics.message
        for k in range(2, 8):  # a push: the LQR alone answers it
            harness.tick(k * 0.005, x=0.005, x_dot=0.2)
        assert not harness.plans
        # New lipfm values: the identification starts afresh (trusted again).
        old = generator.identifier
        assert generator.set_parameters([Parameter('lipfm.mass_scale', value=1.15)])[0].successful
        harness.tick(0.05)
        assert generator.identifier is not old and generator.identifier.samples == 0
        assert generator._commander_for_tick().model_trusted


@pytest.mark.parametrize('name, value', [('adaptation.model_tolerance', 0.0),
                                         ('adaptation.lag', 0.05),
                                         ('adaptation.forget_time', 0.1),
                                         ('adaptation.cold_wait', -1.0)])
def test_bad_adaptation_parameters_are_refused_naming_them(ros_context, name, value):
    reflex = controlled_reflex()
    try:
        before = reflex.generator.config
        result = reflex.generator.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and name in result.reason
        assert reflex.generator.config is before
    finally:
        for node in reflex.nodes():
            node.destroy_node()


def test_standalone_generator_does_not_identify(ros_context):
    from hip_reflex.nodes.generator_node import PrimitiveGenerator
    node = PrimitiveGenerator(standalone=True)
    try:
        assert node.config.commander.adaptation.enabled  # the setting ...
        commander = node._commander_for_tick()
        assert commander.identifier is None and node.adapted_gain() is None  # ... is off
    finally:
        node.destroy_node()
