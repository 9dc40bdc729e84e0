"""
Bad effort commands to sim_bridge over DDS, property-based.

The bridge runs in lockstep in this process (``test_bridge_node.Harness``: a
probe node and the bridge in a background executor).  After one good
command, hypothesis sends ``Float64MultiArray`` commands of a wrong length or
with NaN or inf at some index.  Properties: each is refused with the reason
naming the length or the index and value (``last_rejection`` in
``/diagnostics``), counted (``rejected_commands``), the last good efforts
stay applied (``efforts``) and a refused command never advances lockstep.
Parameters: bad values are refused naming the parameter and the old value is
kept.  ROS_DOMAIN_ID comes from the environment; every wait is bounded.
"""

import math

from hypothesis import given, HealthCheck, settings
from hypothesis import strategies as st
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from test_bridge_node import Harness

pytestmark = [pytest.mark.ros, pytest.mark.sim]

GOOD = [0.5, 1.0, -0.5, -1.0]  # [N m]
FUZZ = {'deadline': None, 'suppress_health_check': [HealthCheck.function_scoped_fixture,
                                                    HealthCheck.too_slow]}


@pytest.fixture(scope='module')
def bridge():
    pytest.importorskip('pybullet')
    ctx = Context()
    rclpy.init(context=ctx)
    h = Harness(ctx, mode='lockstep', lockstep_timeout=5.0, diagnostics_period=0.05)
    h.command = GOOD
    h.run_ticks(1)
    h.wait_for(lambda: False, 0.1)
    yield h
    h.close()
    ctx.try_shutdown()


def latest_commands_status(h):
    """Return the key values of the newest 'sim_bridge: commands' status (or {})."""
    for array in reversed(list(h.diagnostics)):
        for status in array.status:
            if status.name == 'sim_bridge: commands':
                return {kv.key: kv.value for kv in status.values}
    return {}


@st.composite
def bad_command(draw):
    """Return ``(data, reason text)``: a command of a wrong length or with a non-finite value."""
    if draw(st.booleans()):
        n = draw(st.integers(0, 9).filter(lambda k: k != 4))
        data = draw(st.lists(st.floats(-50.0, 50.0), min_size=n, max_size=n))
        return data, f'effort command has {n} values, expected 4'
    data = draw(st.lists(st.floats(-50.0, 50.0), min_size=4, max_size=4))
    i = draw(st.integers(0, 3))
    data[i] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
    for k in range(i + 1, 4):  # later bad values too (the reason names the first)
        if draw(st.booleans()):
            data[k] = math.nan
    return data, f'data[{i}] = {data[i]} is not finite'


@settings(max_examples=40, **FUZZ)
@given(bad_command())
def test_bad_commands_are_refused_with_the_reason_and_the_good_efforts_kept(bridge, case):
    h = bridge
    data, reason = case
    before = int(latest_commands_status(h).get('rejected_commands', '0'))
    steps = len(h.joint_states)
    h.send(data)

    def refused():
        values = latest_commands_status(h)
        return int(values.get('rejected_commands', '0')) == before + 1
    assert h.wait_for(refused, 5.0), latest_commands_status(h)
    values = latest_commands_status(h)
    assert reason in values['last_rejection'], (reason, values['last_rejection'])
    assert values['efforts'] == '0.5 1 -0.5 -1'  # the last good command is still applied
    assert len(h.joint_states) == steps  # a refused command does not advance lockstep


#: Run-time parameters of the bridge with their ranges (sim_bridge/bridge_config.py).
RANGES = {'command_timeout': (0.001, 10.0), 'push_duration': (0.001, 10.0),
          'initial_x': (-0.2, 0.2), 'initial_x_dot': (-3.0, 3.0),
          'initial_theta': (-1.3, 1.3), 'initial_theta_dot': (-10.0, 10.0)}


@st.composite
def bad_parameter(draw):
    """Return ``(name, value)``: a run-time bridge parameter and a value outside its range."""
    name = draw(st.sampled_from(sorted(RANGES)))
    low, high = RANGES[name]
    value = draw(st.one_of(st.sampled_from([math.nan, math.inf, -math.inf]),
                           st.floats(-1e300, low, exclude_max=True),
                           st.floats(high, 1e300, exclude_min=True)))
    return name, value


@settings(max_examples=60, **FUZZ)
@given(bad_parameter())
def test_bad_bridge_parameters_are_refused_naming_them_and_the_old_value_kept(bridge, case):
    name, value = case
    node = bridge.bridge
    old = node.get_parameter(name).value
    result = node.set_parameters([Parameter(name, value=value)])[0]
    assert not result.successful, (name, value)
    assert name in result.reason, result.reason
    assert node.get_parameter(name).value == old


def test_a_read_only_parameter_is_refused_naming_it(bridge):
    node = bridge.bridge
    result = node.set_parameters([Parameter('lockstep_timeout', value=1.0)])[0]
    assert not result.successful and 'lockstep_timeout' in result.reason
    assert node.get_parameter('lockstep_timeout').value == 5.0
