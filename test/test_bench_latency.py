"""Tests of the pure helpers of ``benchmarks/bench_latency.py`` (no processes, no timing)."""

import importlib.util
from pathlib import Path
import sys

from hip_reflex.nodes.lqr_node import lqr_config_from, LQR_SPECS
import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / 'benchmarks'
if str(BENCHMARKS) not in sys.path:  # the benchmarks import their shared `machine` module
    sys.path.insert(0, str(BENCHMARKS))
_SPEC = importlib.util.spec_from_file_location('bench_latency', BENCHMARKS / 'bench_latency.py')
bench_latency = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(bench_latency)


def test_push_sizes_cycle_through_distinct_levels():
    rates = [bench_latency.push_rate_of(k, 0.1) for k in range(2 * bench_latency.LEVELS)]
    assert len(set(rates)) == bench_latency.LEVELS
    assert rates[:bench_latency.LEVELS] == rates[bench_latency.LEVELS:]
    assert min(rates) == pytest.approx(0.1)


def test_expected_hip_effort_is_the_lqr_pitch_rate_term():
    """Pitch rate with counter-rotating hips moves no CoM: hip = -tau/2 = K3 rate / 2."""
    gain = lqr_config_from({spec.name: spec.default for spec in LQR_SPECS}).gain
    for rate in (0.0, 0.1, 0.17):
        assert bench_latency.expected_hip_effort(rate) == pytest.approx(
            gain[3] * rate / 2.0, abs=1e-9)


def test_match_answers_takes_the_first_matching_answer_in_the_window():
    pushes = [(1_000, 0), (5_000, 1), (9_000, 2)]
    times = [900, 1_500, 2_000, 6_000, 6_500, 70_000]
    values = [0.0, 9.0, 1.0, 0.0, 2.0, 3.0]  # push 0 -> 1.0, push 1 -> 2.0, push 2 -> 3.0
    out = bench_latency.match_answers(pushes, times, values, lambda k: k + 1.0, 0.1,
                                      window_ns=50_000)
    # push 2's answer came after its window: lost, not timed.
    assert out == pytest.approx([1_000 * 1e-6, 1_500 * 1e-6])


def test_an_answer_before_the_push_does_not_count():
    out = bench_latency.match_answers([(1_000, 0)], [500], [1.0], lambda k: 1.0, 0.1)
    assert out == []
