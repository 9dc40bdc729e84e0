"""The deployed model: the controller's LIPFM follows the robot model."""

from hip_reflex.control.control_defaults import (effective_lipfm, IDENTIFIED, IDENTIFIED_SCALE,
                                                 lipfm_scale)
from hip_reflex.model.robot_model import RobotModel
import pytest


def test_the_identified_model_is_the_factors_on_the_default_robot():
    # scripts/identify_sim.py's numbers (docs/control.md), to their printed precision.
    assert (IDENTIFIED.mass, IDENTIFIED.com_height, IDENTIFIED.inertia) == pytest.approx(
        (22.0397, 0.40993, 1.6119), rel=1e-7)
    assert IDENTIFIED.tau_max == 20.0


def test_the_lipfm_follows_every_robot_parameter_it_depends_on():
    robot = RobotModel(trunk_mass=30.0, thigh_mass=1.0, shank_mass=0.5, com_height=0.45,
                       trunk_inertia=2.0, hip_torque_limit=40.0, gravity=9.8)
    s_m, s_z, s_j = 1.1, 0.9, 1.2
    lipfm = effective_lipfm(robot, (s_m, s_z, s_j))
    assert lipfm.mass == pytest.approx(s_m * (30.0 + 2 * (1.0 + 0.5)))  # trunk + 2 legs
    assert lipfm.com_height == pytest.approx(s_z * 0.45)
    assert lipfm.inertia == pytest.approx(s_j * 2.0)
    assert (lipfm.tau_max, lipfm.gravity) == (40.0, 9.8)
    assert lipfm_scale(lipfm, robot) == pytest.approx((s_m, s_z, s_j))
    rigid = effective_lipfm(robot, (1.0, 1.0, 1.0))
    assert rigid == robot.lipfm_params()


def test_the_default_factors_round_trip():
    assert lipfm_scale(IDENTIFIED, RobotModel()) == pytest.approx(IDENTIFIED_SCALE, rel=1e-12)


@pytest.mark.parametrize('scale', [(1.0, 1.0), (1.0, 0.0, 1.0), (1.0, float('nan'), 1.0),
                                   (-1.0, 1.0, 1.0), (True, 1.0, 1.0)])
def test_bad_factors_are_refused_naming_them(scale):
    with pytest.raises(ValueError, match='scale must be 3 finite numbers'):
        effective_lipfm(RobotModel(), scale)
