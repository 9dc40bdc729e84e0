"""Tests of the generator's pure policy: the Commander's rebuild and the best-effort limit."""

from dataclasses import replace

from hip_reflex.control.best_effort import BestEffortLimit
from hip_reflex.control.command import Command, Mode
from hip_reflex.control.commander import CommanderConfig
from hip_reflex.control.commander_keeper import CommanderKeeper
from hip_reflex.control.control_defaults import lqr_gain, TUNED_Q, TUNED_R
from hip_reflex.estimation.adaptation import AdaptationConfig
from hip_reflex.model.robot_model import RobotModel

MODEL = RobotModel()
LIPFM = MODEL.lipfm_params()
CONFIG = CommanderConfig(lqr_gain=lqr_gain(LIPFM, TUNED_Q, TUNED_R),
                         adaptation=AdaptationConfig(enabled=True))


def test_same_settings_same_commander_and_the_identifier_outlives_a_rebuild():
    keeper = CommanderKeeper(standalone=False)
    first = keeper.commander_for(CONFIG, CONFIG, MODEL, LIPFM)
    assert keeper.commander_for(CONFIG, CONFIG, MODEL, LIPFM) is first
    assert first.identifier is keeper.identifier is not None
    other = replace(CONFIG, controller='lqr')
    second = keeper.commander_for(other, other, MODEL, LIPFM)
    assert second is not first and second.identifier is first.identifier
    assert keeper.identifier_builds == 1


def test_standalone_identification_is_off():
    keeper = CommanderKeeper(standalone=True)
    assert keeper.commander_for(CONFIG, CONFIG, MODEL, LIPFM).identifier is None


def test_best_effort_ends_after_its_duration_and_a_new_push_restarts_it():
    limit = BestEffortLimit()
    effort = Command(0.0, Mode.UNRECOVERABLE, 1.0, (0.0,) * 4, 'best effort')
    assert not limit.expired(effort, 1.0, True, 0.5)
    assert not limit.expired(effort, 1.4, False, 0.5)
    assert not limit.expired(effort, 1.45, True, 0.5)  # a new push
    assert limit.expired(effort, 1.95, False, 0.5)
    standing = Command(0.0, Mode.STANDING, 0.0, (0.0,) * 4, 'standing')
    assert not limit.expired(standing, 2.0, False, 0.5)
    assert not limit.expired(effort, 2.1, False, 0.5)  # timed afresh
