"""SimConfig: defaults equal config/sim.yaml, validation names the bad value."""

from pathlib import Path

import pytest

from sim_bridge.config import SeaParams, SimConfig, SimConfigError
from sim_bridge.urdf_model import build_urdf

YAML = Path(__file__).resolve().parents[1] / 'config' / 'sim.yaml'


def test_defaults_equal_the_yaml_file():
    assert SimConfig.from_yaml(YAML) == SimConfig()


def test_paper_values():
    cfg = SimConfig()
    assert cfg.trunk_mass == 20.0 and cfg.trunk_pitch_inertia == 1.6
    assert cfg.leg_mass == pytest.approx(0.9)
    assert cfg.total_mass == pytest.approx(21.8)
    assert cfg.hip_torque_limit_total == 20.0
    assert cfg.com_height == 0.4 and cfg.ground_friction == 0.8 and cfg.time_step == 0.001


def test_dict_round_trip_and_dotted_keys():
    cfg = SimConfig(trunk_mass=25.0, actuator_mode='ideal',
                    knee_actuator=SeaParams(stiffness=500.0, torque_limit=40.0))
    assert SimConfig.from_dict(cfg.to_dict()) == cfg
    dotted = SimConfig.from_dict({'robot.trunk_mass': 25.0, 'actuators.mode': 'ideal',
                                  'actuators.hip.kp': 4.0, 'node_param': 1})
    assert dotted.trunk_mass == 25.0 and dotted.actuator_mode == 'ideal'
    assert dotted.hip_actuator.kp == 4.0
    # Knee keeps its own defaults when only one knee value is given.
    knee = SimConfig.from_dict({'actuators': {'knee': {'kp': 3.0}}}).knee_actuator
    assert knee.kp == 3.0 and knee.torque_limit == SimConfig().knee_actuator.torque_limit


@pytest.mark.parametrize('data, word', [
    ({'robot': {'trunk_mas': 1.0}}, 'robot.trunk_mas'),
    ({'actuators': {'hip': {'stiff': 1.0}}}, 'actuators.hip.stiff'),
    ({'robot': {'trunk_mass': -1.0}}, 'trunk_mass'),
    ({'robot': {'com_height': 0.6}}, 'com_height'),
    ({'actuators': {'mode': 'magic'}}, 'actuator_mode'),
    ({'robot': {'joint_names': ['a', 'a', 'b', 'c']}}, 'joint_names'),
    ({'robot': {'thigh_com_fraction': 1.5}}, 'thigh_com_fraction'),
    ({'robot': {'time_step': float('nan')}}, 'time_step'),
    ({'robot': {'trunk_com_offset_x': 0.09}}, 'trunk_com_offset_x'),
    ({'robot': {'trunk_com_offset_z': -0.2}}, 'trunk_com_offset_z'),
    ({'robot': {'trunk_com_offset_z': float('inf')}}, 'trunk_com_offset_z'),
])
def test_bad_values_are_rejected_by_name(data, word):
    with pytest.raises(SimConfigError, match=word):
        SimConfig.from_dict(data)


def test_missing_file_and_section(tmp_path):
    with pytest.raises(SimConfigError, match='cannot read'):
        SimConfig.from_yaml(tmp_path / 'nope.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('other: {}\n')
    with pytest.raises(SimConfigError, match='sim_bridge'):
        SimConfig.from_yaml(bad)


def test_urdf_carries_the_config_values():
    cfg = SimConfig(trunk_mass=23.5, trunk_pitch_inertia=1.9,
                    joint_names=('lh', 'lk', 'rh', 'rk'))
    text = build_urdf(cfg)
    assert '<mass value="23.5"/>' in text
    assert 'iyy="1.9"' in text
    for name in ('lh', 'lk', 'rh', 'rk'):
        assert f'<joint name="{name}"' in text
