"""Tests of hip_reflex.planning.batch.solve_primitives_batch against the scalar solver."""

from hip_reflex import InvalidParameter, InvalidState, LipfmParams, solve_primitive
from hip_reflex import UnrecoverableDisturbance
from hip_reflex.planning.batch import REASON_CODES, solve_primitives_batch
import numpy as np
import pytest

ROBOT = LipfmParams(mass=21.8, com_height=0.4, inertia=1.6, tau_max=20.0, gravity=9.81)


def random_states(n, seed):
    rng = np.random.default_rng(seed)
    states = np.column_stack([rng.uniform(-0.03, 0.03, n), rng.uniform(-1.1, 1.1, n),
                              rng.uniform(-0.4, 0.4, n), rng.uniform(-2.0, 2.0, n)])
    states[::7, 2:] = 0.0  # STB states
    states[::11, 1] = -ROBOT.omega * states[::11, 0]  # ATB states (S0 = 0)
    states[::13, 3] = -np.sign(states[::13, 2]) * 1.5  # opposite-sign posture
    states[5] = 0.0
    states[6] = [0.0, 0.999 * ROBOT.phi, 0.0, 0.0]  # beyond the default duration
    return states


def test_batch_equals_scalar_solver():
    states = random_states(3000, seed=3)
    result = solve_primitives_batch(states, ROBOT)
    assert result.T.shape == result.a.shape == result.sign.shape == (3000,)
    reasons = set()
    for i, row in enumerate(states):
        try:
            prim = solve_primitive(row, ROBOT, kind='UTB')
        except UnrecoverableDisturbance as err:
            assert not result.recoverable[i]
            assert REASON_CODES[int(result.reason[i])] == err.reason
            assert np.isnan(result.T[i]) and result.sign[i] == 0
            reasons.add(err.reason)
            continue
        assert result.recoverable[i] and result.reason[i] == 0
        assert result.sign[i] == prim.sign
        assert result.T[i] == pytest.approx(prim.T, rel=1e-12, abs=1e-15)
        assert result.a[i] == pytest.approx(prim.a, abs=1e-10)
        assert result.b[i] == pytest.approx(prim.b, abs=1e-10)
    assert reasons == {'capture_limit', 'duration_limit'}
    np.testing.assert_allclose(result.stable_offset, ROBOT.omega * states[:, 0] + states[:, 1])


def test_batch_max_duration_and_empty():
    states = random_states(200, seed=4)
    short = solve_primitives_batch(states, ROBOT, max_duration=0.3)
    assert np.all(short.T[short.recoverable] <= 0.3)
    empty = solve_primitives_batch(np.zeros((0, 4)), ROBOT)
    assert empty.T.shape == (0,)


@pytest.mark.parametrize('states, match', [
    (np.zeros((3, 3)), 'shape'), (np.zeros(4), 'shape'), ([[0, 0, 0, np.nan]], 'finite'),
    ([[0, 0, 0, np.inf]], 'finite'), ([['a', 0, 0, 0]], 'numeric'),
])
def test_batch_bad_states(states, match):
    with pytest.raises(InvalidState, match=match):
        solve_primitives_batch(states, ROBOT)


def test_batch_bad_params():
    with pytest.raises(InvalidParameter, match='params'):
        solve_primitives_batch(np.zeros((1, 4)), None)
    with pytest.raises(InvalidParameter, match='max_duration'):
        solve_primitives_batch(np.zeros((1, 4)), ROBOT, max_duration=-1.0)
