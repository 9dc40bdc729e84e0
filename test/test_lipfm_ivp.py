"""
Independent numerical reference for the LIPFM: scipy solve_ivp, segment by segment.

``integrate_ivp`` integrates Eqs. (3)-(4) of the paper in the original
coordinates ``(x, x_dot, theta, theta_dot)`` with DOP853 at tight tolerances,
one constant-torque segment at a time (so no switching instant is stepped
over) and with ``max_step`` 1/20 of the segment being integrated.  It
shares no code with :mod:`hip_reflex.model.lipfm`.  Other test modules import it.

"""

import math

import numpy as np
from scipy.integrate import solve_ivp

RTOL = 1e-12
ATOL = 1e-13


def _rhs(mass, com_height, inertia, gravity, tau):
    def f(_t, y):
        return (y[1], gravity / com_height * y[0] - tau / (mass * com_height),
                y[3], tau / inertia)
    return f


def integrate_segments(y0, segments, mass, com_height, inertia, gravity, t_end):
    """
    Integrate through ``segments`` ``[(duration, tau), ...]`` up to ``t_end``.

    Torque is zero after the last segment.  Returns the state at ``t_end``.

    """
    y = np.asarray(y0, dtype=float)
    pieces = [(d, tau) for d, tau in segments if d > 0.0]
    elapsed = 0.0
    for duration, tau in pieces + [(math.inf, 0.0)]:
        stop = min(duration, t_end - elapsed)
        if stop <= 0.0:
            break
        if stop < 1e-12:
            # Too short for solve_ivp's step control; one Euler step is exact to O(stop^2).
            y = y + stop * np.asarray(_rhs(mass, com_height, inertia, gravity, tau)(0.0, y))
            elapsed += stop
            continue
        # Each segment is integrated on its own, with steps of at most 1/20 of it.
        sol = solve_ivp(_rhs(mass, com_height, inertia, gravity, tau), (0.0, stop), y,
                        method='DOP853', rtol=RTOL, atol=ATOL, max_step=stop / 20.0)
        if not sol.success:
            raise RuntimeError(sol.message)
        y = sol.y[:, -1]
        elapsed += stop
    return y


def integrate_ivp(state, params, primitive, t_end):
    """State at ``t_end`` under ``primitive.torque``, by solve_ivp (independent of lipfm)."""
    t_a, t_b, t_end_prim = (primitive.a * primitive.T, primitive.b * primitive.T,
                            primitive.T)
    tau = primitive.sign * primitive.tau_max
    segments = [(t_a, tau), (t_b - t_a, -tau), (t_end_prim - t_b, tau)]
    return integrate_segments(state, segments, params.mass, params.com_height, params.inertia,
                              params.gravity, t_end)


def test_reference_matches_lipm_closed_form_without_torque():
    # x(t) = x0 cosh(wt) + xd0 sinh(wt)/w for tau = 0 (paper Eq. 10 with Phi = 0).
    m, z0, j, g = 10.0, 0.4, 0.8, 9.8
    w = math.sqrt(g / z0)
    y = integrate_segments([0.01, -0.03, 0.2, -0.5], [], m, z0, j, g, 0.7)
    assert y[0] == np.float64(y[0])
    assert abs(y[0] - (0.01 * math.cosh(0.7 * w) - 0.03 * math.sinh(0.7 * w) / w)) < 1e-11
    assert abs(y[1] - (0.01 * w * math.sinh(0.7 * w) - 0.03 * math.cosh(0.7 * w))) < 1e-10
    assert abs(y[2] - (0.2 - 0.5 * 0.7)) < 1e-11
    assert abs(y[3] + 0.5) < 1e-12


def test_reference_constant_torque_pitch_is_parabola():
    y = integrate_segments([0.0, 0.0, 0.1, 0.2], [(0.3, 5.0)], 10.0, 0.4, 0.8, 9.8, 0.3)
    alpha = 5.0 / 0.8
    assert abs(y[2] - (0.1 + 0.2 * 0.3 + 0.5 * alpha * 0.09)) < 1e-11
    assert abs(y[3] - (0.2 + alpha * 0.3)) < 1e-11
