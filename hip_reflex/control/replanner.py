"""
Closed-loop primitives: re-planning and tracking, ROS-free.

The paper's primitives are open loop; on the simulated biped the LIPFM
mismatch (leg masses, rolling foot, SEA lag) grows like ``e^{omega t}`` and
the open-loop STB falls on the paper's push (docs/reproduction.md).  Two closed-loop
followers of a primitive, both ticked at the control rate by
:class:`hip_reflex.control.commander.Commander`:

:class:`ReplanningFollower` (``controller='replan'``)
    Plans with the torque budget ``kappa tau_max`` (headroom) and re-solves
    from the measured state every ``replan_period`` and right after each
    switching time.  While the running plan is in its first segment the
    re-plan is a fresh three-segment primitive
    (:func:`hip_reflex.planning.solver.solve_primitive`); past ``aT`` it is the
    two-segment remainder and past ``bT`` the one-segment remainder, solved
    directly with the torque level free (:mod:`hip_reflex.planning.remainder`), which
    keeps the plan continuous at the feasibility boundaries ``a ~ 0``,
    ``b ~ 1``.
:class:`TrackingFollower` (``controller='closed_loop'``, the default, or ``'tracking'``)
    Tracks the nominal LIPFM trajectory of the primitive planned at the push
    (closed form, :func:`hip_reflex.model.lipfm.propagate`) with the LQR on the
    deviation, ``tau = tau_nom(t) - K (s - s_nom(t))``: the LIPFM is linear,
    so the deviation obeys the same dynamics and the LQR stabilises it within
    the headroom ``(1 - kappa) tau_max``.

Both advance every switching time by ``switch_advance`` (the effective SEA
delay, docs/simulation.md: ~5 ms), respect the pitch limit and friction in the
plan, and hand over to the LQR by a state rule: inside the *hand-over box*
(``|S|``, ``|theta|``, ``|theta_dot|`` small and the LQR unsaturated) or at
the plan's end.  After a hand-over the commander re-plans only on a new push
or if ``|S|`` leaves the larger *re-entry* bound (hysteresis).

The followers are in :mod:`hip_reflex.control.replanning_follower` and
:mod:`hip_reflex.control.tracking_follower`, their common base in
:mod:`hip_reflex.control.follower_base`, the
settings in :mod:`hip_reflex.control.closed_loop_config` and the stable-orbit
reference in :mod:`hip_reflex.control.orbit`; every public name is importable
from here.

"""

from hip_reflex.control.closed_loop_config import ClosedLoopConfig, CONTROLLERS
from hip_reflex.control.orbit import orbit_deviation, orbit_reference
from hip_reflex.control.replanning_follower import ReplanningFollower
from hip_reflex.control.tracking_follower import TrackingFollower

__all__ = ['CONTROLLERS', 'ClosedLoopConfig', 'ReplanningFollower', 'TrackingFollower',
           'orbit_deviation', 'orbit_reference']
