"""Tests of the bridge parameter specifications, validation and frozen config."""

import dataclasses
import math

import pytest

from sim_bridge.bridge_config import (BRIDGE_PARAMETERS, BridgeConfig, BridgeParameterError,
                                      sim_parameter_specs, validate_parameter)
from sim_bridge.config import SimConfig


def test_specs_and_config_fields_agree():
    fields = {f.name: f.default for f in dataclasses.fields(BridgeConfig)}
    specs = {s.name: s.default for s in BRIDGE_PARAMETERS}
    assert set(fields) == set(specs)
    for name, default in specs.items():
        expected = tuple(default) if isinstance(default, list) else default
        assert fields[name] == expected, name


def test_every_spec_is_documented_with_units_and_valid_default():
    for spec in BRIDGE_PARAMETERS:
        assert len(spec.description) > 15, spec.name
        if isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool):
            assert '[' in spec.description, f'{spec.name} description has no units'
            assert spec.low is not None and spec.high is not None, spec.name
        validate_parameter(spec.name, spec.default)


@pytest.mark.parametrize('name, value, message', [
    ('mode', 'fast', "mode must be one of ('realtime', 'lockstep')"),
    ('mode', 3, 'mode must be a string'),
    ('command_timeout', 0.0, 'command_timeout = 0.0 is below the minimum'),
    ('command_timeout', math.nan, 'command_timeout must be finite'),
    ('push_duration', 11.0, 'push_duration = 11.0 is above the maximum'),
    ('max_catch_up_steps', 2.5, 'max_catch_up_steps must be an integer'),
    ('gui', 1, 'gui must be a bool'),
    ('lockstep_timeout', True, 'lockstep_timeout must be a number'),
    ('joints', ['a', 'b', 'c'], 'joints must name the 4 joints'),
    ('joints', ['a', 'a', 'b', 'c'], 'joints must be distinct'),
    ('joints', ['a', '', 'b', 'c'], 'joints must be distinct non-empty'),
    ('imu_frame_id', 'imu link', 'imu_frame_id'),
    ('initial_theta', 2.0, 'initial_theta = 2.0 is above the maximum'),
    ('no_such_parameter', 1.0, "unknown bridge parameter 'no_such_parameter'"),
])
def test_validate_rejects_naming_the_parameter(name, value, message):
    with pytest.raises(BridgeParameterError, match=message.replace('(', r'\(').replace(
            ')', r'\)')):
        validate_parameter(name, value)


def test_config_is_frozen_and_validated():
    config = BridgeConfig.from_parameters({'mode': 'lockstep', 'joints': ['a', 'b', 'c', 'd']})
    assert config.mode == 'lockstep' and config.joints == ('a', 'b', 'c', 'd')
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.mode = 'realtime'
    with pytest.raises(BridgeParameterError, match='command_timeout'):
        BridgeConfig(command_timeout=-1.0)
    with pytest.raises(BridgeParameterError, match='unknown bridge parameter'):
        BridgeConfig.from_parameters({'bogus': 1})
    assert BridgeConfig(initial_x_dot=0.2).initial_state == {
        'x': 0.0, 'x_dot': 0.2, 'theta': 0.0, 'theta_dot': 0.0}


def _flatten(data, prefix=''):
    out = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f'{prefix}{key}.'))
        else:
            out[f'{prefix}{key}'] = value
    return out


def test_sim_specs_cover_the_sim_config():
    specs = {s.name: s for s in sim_parameter_specs()}
    expected = _flatten(SimConfig().to_dict())
    assert set(specs) == set(expected)
    for name, spec in specs.items():
        assert spec.default == expected[name], name
        assert spec.read_only, name
        assert spec.description, name
    # SimConfig.from_dict reads the specs' names back into the same config.
    rebuilt = SimConfig.from_dict({name: spec.default for name, spec in specs.items()})
    assert rebuilt == SimConfig()


def test_sim_yaml_node_section_matches_the_defaults():
    import yaml
    from pathlib import Path
    path = Path(__file__).resolve().parents[1] / 'config' / 'sim.yaml'
    params = yaml.safe_load(path.read_text())['/**/sim_bridge']['ros__parameters']
    node_values = {k: v for k, v in params.items() if k not in ('robot', 'actuators')}
    assert BridgeConfig.from_parameters(node_values) == BridgeConfig()
    assert set(node_values) == {s.name for s in BRIDGE_PARAMETERS}
