"""Tests of scripts/reproduce.py: the pure-model part and its numbers, checked independently."""

import math
from pathlib import Path
import sys

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'scripts'))
import reproduce  # noqa: E402

PAPER = reproduce.PAPER


def _stb_residual(T, s0):
    """Corrected Eq. (17), evaluated directly: S(T) of the STB from S0 (no solver)."""
    w, phi = PAPER.omega, PAPER.phi
    sign = 1.0 if s0 >= 0 else -1.0
    return (s0 * math.exp(w * T)
            - sign * phi * (math.exp(w * T) - 2 * math.exp(0.75 * w * T)
                            + 2 * math.exp(0.25 * w * T) - 1))


@pytest.fixture(scope='module')
def result():
    return reproduce.pure_model()


def test_paper_parameters():
    assert PAPER.omega == pytest.approx(math.sqrt(9.8 / 0.4))
    assert PAPER.phi == pytest.approx(20.0 / (10.0 * 0.4 * math.sqrt(9.8 / 0.4)))
    assert PAPER.sigma == pytest.approx(25.0)


def test_fig3_duration_against_the_closed_form(result):
    fig3 = result['fig3']
    T = fig3['solved'].primitive.T
    # the polynomial root and Eq. (17) evaluated directly agree with the solver
    assert fig3['closed_form_T'] == pytest.approx(T, abs=1e-9)
    assert _stb_residual(T, -0.15) == pytest.approx(0.0, abs=1e-9)
    assert _stb_residual(T + 1e-3, -0.15) * _stb_residual(T - 1e-3, -0.15) < 0.0
    assert round(T, 4) == 0.4956
    assert abs(T - fig3['paper_T']) < 5e-4
    assert fig3['solved'].end_error < 1e-9


def test_fig3_end_states_cross_the_orbit_at_the_solution(result):
    """The family's end states change side of the stable orbit between 0.48 and 0.50 s."""
    finals = result['fig3']['finals']
    s_end = PAPER.omega * finals[:, 0] + finals[:, 1]
    durations = reproduce.FIG3_DURATIONS
    crossing = np.nonzero(np.diff(np.sign(s_end)))[0]
    assert crossing.size == 1
    k = crossing[0]
    assert durations[k] < result['fig3']['solved'].primitive.T < durations[k + 1]


def test_closed_form_rejects_an_offset_beyond_phi():
    with pytest.raises(ValueError, match='Phi'):
        reproduce.stb_duration_closed_form(1.2 * PAPER.phi)


def test_fig5_differs_from_the_paper_and_is_confirmed_by_solve_ivp(result):
    fig5 = result['fig5']
    prim = fig5['solved'].primitive
    assert prim.T == pytest.approx(0.49830, abs=1e-5)
    assert prim.sign == 1
    assert fig5['ivp_error'] < 1e-7
    # the paper's 0.658 s leaves the CoM far from the orbit with J = 0.8 ...
    assert abs(fig5['paper_end_s']) > 0.1
    # ... and is the solution for J = 1.50 kg m^2 (docs/paper_notes.md)
    j = fig5['inertia_for_paper_T']
    assert j == pytest.approx(1.50, abs=0.01)
    p = reproduce.LipfmParams(mass=10.0, com_height=0.4, inertia=j, tau_max=20.0, gravity=9.8)
    assert reproduce.solve_primitive(reproduce.FIG5_STATE, p, 'ATB').T == pytest.approx(
        0.658, abs=1e-5)


def test_fig6_cases_and_end_states(result):
    rows = result['fig6']
    assert [r.case for r in rows] == [1, 3, 4, 5, 6, 8]
    assert [r.primitive.sign for r in rows] == [1, 1, -1, 1, -1, -1]
    for r in rows:
        assert r.end_error < 1e-9
        assert 0.0 <= r.primitive.a <= r.primitive.b <= 1.0
    third = rows[2].primitive
    assert (third.T, third.a, third.b) == pytest.approx((0.3926, 0.1410, 0.7174), abs=1e-4)


def test_fig4_states_all_recovered(result):
    for r in result['fig4']:
        assert r.primitive.kind == 'STB'
        assert r.end_error < 1e-9


def test_tables_and_pictures(result, tmp_path):
    text = reproduce.model_tables(result)
    assert '| 3 | T_STB' in text and '0.4956' in text and '0.4983' in text
    paths = reproduce.draw_model(result, tmp_path)
    assert [p.name for p in paths] == ['repro_fig3.png', 'repro_fig4.png', 'repro_fig5.png',
                                       'repro_fig6.png']
    for p in paths:
        assert p.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_robot_predictions_match_paper_notes():
    rows, _models = reproduce.robot_predictions()
    assert rows['STB']['nominal'].primitive.T == pytest.approx(1.042, abs=1e-3)
    assert rows['ATB']['nominal'].primitive.T == pytest.approx(0.761, abs=1e-3)
    assert rows['UTB']['nominal'].primitive.T == pytest.approx(1.178, abs=1e-3)


def test_summarise_counts_a_fall_as_infinite():
    runs = [{'recovery_time': 1.0, 'fell': False, 'peak_pitch': 0.5, 'peak_tau': 20.0},
            {'recovery_time': None, 'fell': True, 'peak_pitch': 1.4, 'peak_tau': 20.0},
            {'recovery_time': 2.0, 'fell': False, 'peak_pitch': 0.7, 'peak_tau': 18.0}]
    s = reproduce.summarise(runs)
    assert (s['recovered'], s['falls'], s['median'], s['worst']) == (2, 1, 2.0, math.inf)
    assert s['peak_pitch_median'] == 0.7


def test_model_lqr_recovery():
    """From rest the LQR is recovered at once; after the STB push it is slower than T."""
    rows, models = reproduce.robot_predictions()
    params = models['nominal']
    assert reproduce.model_lqr_recovery((0.0, 0.0, 0.0, 0.0), params, duration=1.0) == 0.0
    stb = rows['STB']['nominal']
    t_lqr = reproduce.model_lqr_recovery(stb.state, params)
    assert t_lqr is not None and t_lqr > stb.primitive.T
