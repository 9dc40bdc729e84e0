"""
How smooth a recovery's hip torque is: steps per tick, the planned switches, total variation.

A *torque step* is a tick-to-tick change ``|tau[k] - tau[k-1]|`` larger than
``threshold`` (5 N m per 1 ms tick); consecutive such changes of one sign are
one step (a switch inside a tick is spread over two ticks by the mean
torque, :func:`hip_reflex.planning.primitives.mean_torque`: one switch).  A bang-bang-bang
primitive switches its torque by design at its start and at ``a T`` and
``b T`` (advanced by the followers' ``switch_advance``); a step within
``tolerance`` of such an instant of a followed primitive is *planned*, every
other step is not (the push's LQR reaction, a hand-over, the pitch guard, a
fresh nominal).  The criterion of docs/control.md: at most 2 unplanned steps
per recovery.  The total variation ``sum |tau[k] - tau[k-1]|`` [N m] over the
recovery compares the reflex with the LQR.
"""

from dataclasses import dataclass
from typing import Iterable, Tuple

from hip_reflex.errors import InvalidInput
import numpy as np

__all__ = ['TorqueQuality', 'planned_switches', 'torque_quality']

#: A tick-to-tick change larger than this is a torque step [N m].
STEP_THRESHOLD = 5.0


@dataclass(frozen=True)
class TorqueQuality:
    """
    The torque steps and total variation of one recovery window.

    Attributes
    ----------
    steps : int
        Torque steps (runs of tick-to-tick changes of one sign larger than the threshold).
    planned : int
        Those within the tolerance of a planned switch of a followed primitive.
    unplanned : int
        ``steps - planned``.
    switches : int
        Planned switch instants inside the window.
    total_variation : float
        ``sum |tau[k] - tau[k-1]|`` [N m] in the window.
    unplanned_times : tuple of float
        The stamps [s] of the unplanned steps.

    """

    steps: int
    planned: int
    unplanned: int
    switches: int
    total_variation: float
    unplanned_times: Tuple[float, ...]


def planned_switches(primitives: Iterable, advance: float = 0.0) -> np.ndarray:
    """
    Return the planned switch stamps [s] of the followed primitives.

    Parameters
    ----------
    primitives : iterable of (float, Primitive)
        Start stamp and primitive of each plan (``EpisodeResult.info['primitives']``).
    advance : float
        The followers' switch advance [s]: each switch ``a T``, ``b T`` is
        commanded that much early (the start is not).

    Returns
    -------
    numpy.ndarray
        The start of each primitive and its inner switches (``0 < a``, ``a < b < 1``).

    """
    stamps = []
    for start, prim in primitives:
        stamps.append(float(start))
        t_a, t_b, _ = prim.switch_times()
        if prim.a > 0.0:
            stamps.append(float(start) + t_a - advance)
        if prim.b > prim.a and prim.b < 1.0:
            stamps.append(float(start) + t_b - advance)
    return np.asarray(sorted(stamps), dtype=float)


def torque_quality(time, tau, start: float, end: float, switches=(), *,
                   threshold: float = STEP_THRESHOLD, tolerance: float = 0.0025) -> TorqueQuality:
    """
    Count the torque steps and sum the total variation of ``tau`` in ``[start, end]``.

    Parameters
    ----------
    time, tau : array (n,)
        Tick stamps [s] (increasing) and commanded hip torque [N m].
    start, end : float
        The window [s] (e.g. from the push to its recovery).
    switches : array of float
        Planned switch stamps [s] (:func:`planned_switches`).
    threshold : float
        Step size [N m] per tick, > 0.
    tolerance : float
        A step within this of a planned switch [s] is planned (a switch inside
        a tick is spread over two ticks by the mean torque), >= 0.

    Returns
    -------
    TorqueQuality

    Raises
    ------
    InvalidInput
        If the series differ in length, or the window, threshold or tolerance is bad.

    """
    time = np.asarray(time, dtype=float)
    tau = np.asarray(tau, dtype=float)
    if time.shape != tau.shape or time.ndim != 1:
        raise InvalidInput(f'time and tau must be 1-D of one length, got shapes '
                           f'{time.shape} and {tau.shape}')
    if not (np.isfinite(start) and np.isfinite(end) and end >= start):
        raise InvalidInput(f'the window must be finite with end >= start, got [{start!r}, '
                           f'{end!r}]')
    if not (np.isfinite(threshold) and threshold > 0.0):
        raise InvalidInput(f'threshold must be finite and > 0 [N m], got {threshold!r}')
    if not (np.isfinite(tolerance) and tolerance >= 0.0):
        raise InvalidInput(f'tolerance must be finite and >= 0 [s], got {tolerance!r}')
    switches = np.asarray(switches, dtype=float).reshape(-1)
    inside = np.nonzero((time[1:] >= start) & (time[1:] <= end))[0] + 1
    change = tau[inside] - tau[inside - 1]
    jumps = np.abs(change)
    over = jumps > threshold
    sign = np.sign(change)
    # The first tick of each run of over-threshold changes of one sign.
    first = over & ~(np.concatenate(([False], over[:-1] & (inside[1:] == inside[:-1] + 1)))
                     & (sign == np.concatenate(([0.0], sign[:-1]))))
    big = inside[first]
    near = np.array([switches.size > 0 and np.min(np.abs(switches - time[k])) <= tolerance
                     for k in big], dtype=bool)
    planned = int(near.sum())
    n_switches = int(((switches >= start) & (switches <= end)).sum())
    return TorqueQuality(steps=int(big.size), planned=planned, unplanned=int(big.size) - planned,
                         switches=n_switches, total_variation=float(jumps.sum()),
                         unplanned_times=tuple(float(time[k]) for k in big[~near]))
