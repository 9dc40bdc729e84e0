"""
Parameters: config/reflex.yaml matches the declarations and is validated at start-up.

Every key of the YAML is a parameter the named node declares, of the same
type (floats written with a decimal point); starting the nodes with the file
gives them its values; a file with a bad value is refused at start-up with a
reason naming the parameter (the on-set callback runs before declaration).
"""

from pathlib import Path

from hip_reflex.nodes.classifier_node import CLASSIFIER_SPECS
from hip_reflex.nodes.generator_node import GENERATOR_SPECS
from hip_reflex.nodes.lqr_node import LQR_SPECS
from hip_reflex.nodes.params import ParamSpec
from hip_reflex.nodes.reflex_node import ReflexNode
from hip_reflex.nodes.shared import SHARED_SPECS
import pytest
import rclpy
from rclpy.exceptions import InvalidParameterValueException
import yaml

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[1]
YAML = REPO / 'config' / 'reflex.yaml'
NODE_SPECS = {'/**': SHARED_SPECS, 'disturbance_classifier': CLASSIFIER_SPECS,
              'primitive_generator': GENERATOR_SPECS, 'lqr_fallback': LQR_SPECS}


def flatten(data, prefix=''):
    """Return {'a.b': value} for nested mappings."""
    out = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(flatten(value, f'{prefix}{key}.'))
        else:
            out[f'{prefix}{key}'] = value
    return out


def sections():
    """Return {section: {parameter: value}} of config/reflex.yaml."""
    data = yaml.safe_load(YAML.read_text())
    return {name: flatten(body['ros__parameters']) for name, body in data.items()}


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
            assert list(reflex.lqr.get_parameter('q').value) == values['lqr_fallback']['q']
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
