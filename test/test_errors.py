"""The exception tree: bad input is a ValueError, a control outcome is not."""

import importlib
import inspect
import pkgutil

import hip_reflex
from hip_reflex.errors import (ControlOutcome, HipReflexError, InvalidInput, InvalidParameter,
                               InvalidState, UnrecoverableDisturbance)
import pytest
import sim_bridge
from sim_bridge.errors import InvalidSimInput, SimBridgeError


def _exception_classes(package):
    """Yield every exception class defined in ``package`` (all its modules)."""
    for info in pkgutil.walk_packages(package.__path__, package.__name__ + '.'):
        try:
            module = importlib.import_module(info.name)
        except ImportError:  # an optional dependency (pybullet, matplotlib) missing
            continue
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if issubclass(cls, BaseException) and cls.__module__ == module.__name__:
                yield cls


def test_an_unrecoverable_push_is_a_control_outcome_not_bad_input():
    assert issubclass(UnrecoverableDisturbance, ControlOutcome)
    assert not issubclass(UnrecoverableDisturbance, ValueError)
    with pytest.raises(UnrecoverableDisturbance):
        try:
            raise UnrecoverableDisturbance('|S0| >= Phi', 'capture_limit', 0.5, 0.45, -0.1)
        except ValueError:  # a broad handler of bad input does not swallow it
            pytest.fail('UnrecoverableDisturbance was caught as a ValueError')


def test_bad_input_is_a_value_error_under_the_package_base():
    for cls in (InvalidInput, InvalidParameter, InvalidState):
        assert issubclass(cls, ValueError) and issubclass(cls, HipReflexError)
    assert issubclass(InvalidSimInput, ValueError) and issubclass(InvalidSimInput, SimBridgeError)


@pytest.mark.parametrize('package, base', [(hip_reflex, HipReflexError),
                                           (sim_bridge, SimBridgeError)])
def test_every_exception_the_packages_define_is_in_their_tree(package, base):
    # The estimator's internal control-flow signal (_Reject) never leaves its module.
    outside = sorted(f'{c.__module__}.{c.__name__}' for c in _exception_classes(package)
                     if not issubclass(c, base) and not c.__name__.startswith('_'))
    assert outside == []
