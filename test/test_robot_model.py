"""Tests of hip_reflex.model.robot_model: defaults, validation, from_dict, LIPFM parameters."""

import math

from hip_reflex.model.robot_model import InvalidRobotModel, JOINT_ROLES, RobotModel
import pytest


def test_defaults_match_design():
    model = RobotModel()
    assert model.trunk_mass == 20.0
    assert model.trunk_inertia == 1.6
    assert model.thigh_length == 0.25 and model.shank_length == 0.25
    assert model.leg_mass == pytest.approx(0.9)
    assert model.total_mass == pytest.approx(20.0 + 2 * 0.9)
    assert model.hip_joint_limit == pytest.approx(10.0)
    assert model.joint_names == JOINT_ROLES
    assert model.joint_names == ('left_hip', 'left_knee', 'right_hip', 'right_knee')


@pytest.mark.parametrize('name', [
    'trunk_mass', 'trunk_inertia', 'thigh_length', 'shank_length', 'thigh_mass',
    'shank_mass', 'foot_radius', 'com_height', 'hip_torque_limit', 'knee_torque_limit',
    'gravity'])
@pytest.mark.parametrize('bad', [0.0, -1.0, math.nan, math.inf, -math.inf, 'x', None, True])
def test_rejects_bad_numbers_naming_the_field(name, bad):
    with pytest.raises(InvalidRobotModel, match=name):
        RobotModel(**{name: bad})


def test_invalid_robot_model_is_a_value_error():
    assert issubclass(InvalidRobotModel, ValueError)


@pytest.mark.parametrize('bad', [0, -2, 1.5, True, '2'])
def test_rejects_bad_leg_count(bad):
    with pytest.raises(InvalidRobotModel, match='leg_count'):
        RobotModel(leg_count=bad)


@pytest.mark.parametrize('names', [
    ('a', 'b', 'c'),
    ('a', 'b', 'c', 'd', 'e'),
    ('a', 'b', 'a', 'd'),
    ('a', '', 'c', 'd'),
    ('a', 3, 'c', 'd'),
    'abcd',
    42,
])
def test_rejects_bad_joint_names(names):
    with pytest.raises(InvalidRobotModel, match='joint_names'):
        RobotModel(joint_names=names)


def test_renamed_joints_keep_role_order():
    names = ['l_hip_pitch', 'l_knee', 'r_hip_pitch', 'r_knee']
    model = RobotModel(joint_names=names)
    assert model.joint_names == tuple(names)


def test_unreachable_height_rejected():
    with pytest.raises(InvalidRobotModel, match='com_height'):
        RobotModel(com_height=0.6)


def test_model_is_frozen():
    model = RobotModel()
    with pytest.raises(AttributeError):
        model.trunk_mass = 1.0


def test_from_dict_ros_style_values():
    model = RobotModel.from_dict({'trunk_mass': 18, 'hip_torque_limit': 30.0,
                                  'joint_names': ['a', 'b', 'c', 'd']})
    assert model.trunk_mass == 18.0 and isinstance(model.trunk_mass, float)
    assert model.hip_torque_limit == 30.0
    assert model.joint_names == ('a', 'b', 'c', 'd')
    assert model.shank_length == RobotModel().shank_length


def test_from_dict_unknown_key():
    with pytest.raises(InvalidRobotModel, match='tau_maxx'):
        RobotModel.from_dict({'tau_maxx': 1.0})
    assert RobotModel.from_dict({'tau_maxx': 1.0}, ignore_unknown=True) == RobotModel()


def test_from_dict_bad_value_names_parameter():
    with pytest.raises(InvalidRobotModel, match='hip_torque_limit'):
        RobotModel.from_dict({'hip_torque_limit': -20.0})


def test_lipfm_params():
    pytest.importorskip('hip_reflex.model.lipfm')
    params = RobotModel().lipfm_params()
    assert params.mass == pytest.approx(21.8)
    assert params.com_height == 0.4
    assert params.inertia == 1.6
    assert params.tau_max == 20.0
    assert params.omega == pytest.approx(math.sqrt(9.81 / 0.4))
