"""Tests of the torque-smoothness measures: steps, planned switches, total variation."""

from hip_reflex.control.control_defaults import IDENTIFIED
from hip_reflex.errors import InvalidInput
from hip_reflex.eval.torque_quality import planned_switches, torque_quality
from hip_reflex.planning.primitives import mean_torque
from hip_reflex.planning.solver import solve_primitive
import numpy as np
import pytest

DT = 0.001


def test_a_played_primitive_has_only_its_planned_switches_as_steps():
    prim = solve_primitive((0.0, 0.2, 0.0, 0.5), IDENTIFIED, 'UTB')
    start = 0.1003  # mid-tick: each switch is spread over two ticks by the mean torque
    time = np.arange(0.0, 1.6, DT)
    tau = np.array([mean_torque(prim, t - start, t - start + DT) for t in time])
    switches = planned_switches([(start, prim)])
    assert switches.tolist() == pytest.approx([start, start + prim.a * prim.T,
                                               start + prim.b * prim.T])
    q = torque_quality(time, tau, 0.0, time[-1], switches)
    # The start, a T and b T; the end (back to 0 from full torque) is not a planned switch.
    assert (q.steps, q.planned, q.unplanned, q.switches) == (4, 3, 1, 3)
    assert q.unplanned_times[0] == pytest.approx(start + prim.T, abs=DT)
    # Total variation: 0 -> u, u -> -u, -u -> u, u -> 0.
    assert q.total_variation == pytest.approx(6.0 * prim.tau_max, rel=1e-9)


def test_steps_count_runs_of_one_sign_and_respect_the_threshold_and_window():
    time = np.arange(0.0, 0.02, DT)
    tau = np.zeros_like(time)
    tau[5:] = 4.0  # below the 5 N m threshold
    tau[8:] = 12.0
    tau[9:] = 20.0  # 8 then 8 N m: one step in two ticks
    tau[12:] = 10.0  # down: a second step
    q = torque_quality(time, tau, 0.0, time[-1])
    assert (q.steps, q.planned, q.unplanned) == (2, 0, 2)
    assert q.unplanned_times == pytest.approx((0.008, 0.012))
    assert q.total_variation == pytest.approx(4.0 + 8.0 + 8.0 + 10.0)
    assert torque_quality(time, tau, 0.010, time[-1]).steps == 1
    assert torque_quality(time, tau, 0.0, time[-1], threshold=9.0).steps == 1
    # Planned: within the tolerance of a switch stamp.
    assert torque_quality(time, tau, 0.0, time[-1], [0.0075]).planned == 1
    assert torque_quality(time, tau, 0.0, time[-1], [0.0075], tolerance=0.0).planned == 0


@pytest.mark.parametrize('kwargs, name', [
    ({'tau': np.zeros(3)}, 'time and tau'), ({'start': 1.0, 'end': 0.5}, 'window'),
    ({'threshold': 0.0}, 'threshold'), ({'tolerance': -1.0}, 'tolerance'),
])
def test_bad_input_is_rejected_by_name(kwargs, name):
    args = {'time': np.arange(5) * DT, 'tau': np.zeros(5), 'start': 0.0, 'end': 1.0, **kwargs}
    extra = {k: args.pop(k) for k in ('threshold', 'tolerance') if k in args}
    with pytest.raises(InvalidInput, match=name):
        torque_quality(args['time'], args['tau'], args['start'], args['end'], **extra)
