"""Tests of lqr: Eq. (39), stability, optimality, discrete vs continuous, errors."""

from hip_reflex import InvalidParameter, LipfmParams
from hip_reflex.control.lqr import (closed_loop_eigenvalues, design_lqr, lipfm_matrices,
                                    lqr_torque, saturated_law)
import numpy as np
import pytest
from scipy.linalg import expm, solve_continuous_lyapunov

ROBOT = LipfmParams(mass=21.8, com_height=0.4, inertia=1.6, tau_max=20.0, gravity=9.81)
Q = [200.0, 20.0, 50.0, 5.0]
R = 0.01


def test_eq39_matrices():
    a_mat, b_mat = lipfm_matrices(ROBOT)
    assert a_mat.tolist() == [[0, 1, 0, 0], [9.81 / 0.4, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]]
    assert b_mat.ravel().tolist() == pytest.approx([0, -1 / (21.8 * 0.4), 0, 1 / 1.6])


def test_continuous_gain_stabilises_and_is_optimal():
    gain = design_lqr(ROBOT, Q, R)
    assert gain.shape == (4,)
    assert np.all(closed_loop_eigenvalues(ROBOT, gain).real < 0.0)
    # Optimality, checked independently: the closed-loop cost matrix of K
    # (a Lyapunov equation) is not improved by perturbing K in any direction.
    a_mat, b_mat = lipfm_matrices(ROBOT)
    q_mat = np.diag(Q)

    def cost(k):
        acl = a_mat - b_mat @ k.reshape(1, 4)
        return solve_continuous_lyapunov(acl.T, -(q_mat + R * np.outer(k, k)))

    base = np.trace(cost(gain))
    rng = np.random.default_rng(7)
    for _ in range(20):
        direction = rng.normal(size=4)
        direction *= 1e-3 * np.linalg.norm(gain) / np.linalg.norm(direction)
        assert np.trace(cost(gain + direction)) >= base * (1 - 1e-12)
        assert np.trace(cost(gain - direction)) >= base * (1 - 1e-12)


def test_full_matrix_q_equals_diagonal():
    np.testing.assert_allclose(design_lqr(ROBOT, np.diag(Q), np.array([[R]])),
                               design_lqr(ROBOT, Q, R), rtol=1e-10)


@pytest.mark.parametrize('dt', [0.01, 0.001])
def test_discrete_gain_stabilises_the_zoh_loop(dt):
    gain = design_lqr(ROBOT, Q, R, dt=dt)
    assert np.all(np.abs(closed_loop_eigenvalues(ROBOT, gain, dt)) < 1.0)
    # Independent ZOH: expm of the augmented matrix.
    a_mat, b_mat = lipfm_matrices(ROBOT)
    aug = np.zeros((5, 5))
    aug[:4, :4], aug[:4, 4:] = a_mat, b_mat
    phi = expm(aug * dt)
    ad, bd = phi[:4, :4], phi[:4, 4:]
    assert np.all(np.abs(np.linalg.eigvals(ad - bd @ gain.reshape(1, 4))) < 1.0)


def test_discrete_tends_to_continuous():
    cont = design_lqr(ROBOT, Q, R)
    errors = [np.linalg.norm(design_lqr(ROBOT, Q, R, dt=dt) - cont) / np.linalg.norm(cont)
              for dt in (1e-2, 1e-3, 1e-4)]
    assert errors[0] > errors[1] > errors[2]
    # First-order convergence: ten times smaller dt, about ten times closer.
    assert 5.0 < errors[1] / errors[2] < 20.0
    assert errors[2] < 2e-3


def test_saturated_law():
    gain = design_lqr(ROBOT, Q, R)
    small = [0.001, 0.0, 0.0, 0.0]
    assert lqr_torque(gain, small, 20.0) == pytest.approx(-gain[0] * 0.001)
    assert lqr_torque(gain, [0.5, 0.0, 0.0, 0.0], 20.0) in (20.0, -20.0)
    assert abs(lqr_torque(gain, [-0.5, 1.0, 1.0, -3.0], 5.0)) <= 5.0
    with pytest.raises(InvalidParameter, match='gain'):
        lqr_torque([1.0, 2.0], small, 20.0)
    with pytest.raises(InvalidParameter, match='tau_max'):
        lqr_torque(gain, small, 0.0)


def test_the_fast_saturated_law_of_the_control_path_is_the_checked_law():
    rng = np.random.default_rng(5)
    gain = (-1206.2, -243.3, -20.0, -18.36)
    for _ in range(200):
        x, x_dot, theta, rate = rng.normal(0.0, [0.02, 0.1, 0.3, 1.0])
        assert saturated_law(gain, x, x_dot, theta, rate, 20.0) == pytest.approx(
            lqr_torque(gain, [x, x_dot, theta, rate], 20.0), abs=1e-12)


@pytest.mark.parametrize('q, r, match', [
    ([1.0, -1.0, 1.0, 1.0], R, 'positive semidefinite'),
    ([[1, 2, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], R, 'symmetric'),
    ([1.0, 1.0, 1.0], R, 'shape'),
    ([1.0, float('nan'), 1.0, 1.0], R, 'finite'),
    (Q, 0.0, 'positive definite'),
    (Q, -1.0, 'positive definite'),
    (Q, [1.0, 2.0], 'scalar'),
    (Q, float('inf'), 'finite'),
    ([100.0, 10.0, 0.0, 0.0], R, 'stabilising'),
])
def test_bad_weights_raise_with_messages(q, r, match):
    with pytest.raises(InvalidParameter, match=match):
        design_lqr(ROBOT, q, r)


def test_bad_dt_and_params():
    for bad in (0.0, -0.001, float('nan'), 'x'):
        with pytest.raises(InvalidParameter, match='dt'):
            design_lqr(ROBOT, Q, R, dt=bad)
    with pytest.raises(InvalidParameter, match='params'):
        design_lqr(None, Q, R)


def test_uncontrollable_pair_is_refused(monkeypatch):
    import hip_reflex.control.lqr as lqr_module
    a_mat, _ = lipfm_matrices(ROBOT)
    # A torque that reaches only the trunk cannot steer the CoM.
    monkeypatch.setattr(lqr_module, 'lipfm_matrices',
                        lambda params: (a_mat, np.array([[0.0], [0.0], [0.0], [1.0]])))
    with pytest.raises(InvalidParameter, match='not controllable'):
        lqr_module.design_lqr(ROBOT, Q, R)
