"""
The recovery test: when a pushed robot counts as recovered, and from when.

Recovered: from some time on, to the end of the record, ``|S| < 0.01 m/s``
(``S = omega x + x_dot``, the stable offset, paper Eq. 6), ``|theta| < 0.01
rad`` and ``|theta_dot| < 0.05 rad/s`` on the ground truth, and that has held
for at least :data:`HOLD` at the end (a shorter record cannot tell).  The
recovery time is that moment, from the push.  Every measurement of the
project (the no-ROS runner, the live trials, the demo's episodes, the e2e
tests) uses this one test.
"""

from typing import Optional, Tuple

import numpy as np

#: ``|S|`` [m/s], ``|theta|`` [rad], ``|theta_dot|`` [rad/s] of a recovered robot.
RECOVERY: Tuple[float, float, float] = (0.01, 0.01, 0.05)
#: The test must have held this long at the end of the record [s].
HOLD = 0.5


def settled_since(time, s, theta, theta_dot, *, hold: float = HOLD,
                  thresholds: Tuple[float, float, float] = RECOVERY) -> Optional[float]:
    """
    Return the first time from which the recovery test holds to the end, or None.

    Parameters
    ----------
    time : array (n,)
        Times [s], increasing.
    s, theta, theta_dot : array (n,)
        Stable offset ``S`` [m/s], trunk pitch [rad] and its rate [rad/s].
    hold : float
        The test must have held at least this long at the end [s].
    thresholds : tuple of 3 float
        ``|S|``, ``|theta|``, ``|theta_dot|`` bounds (default :data:`RECOVERY`).

    Returns
    -------
    float or None
        None if the test does not hold at the end, or has held for less than ``hold``.

    """
    time = np.asarray(time, dtype=float)
    if time.size == 0:
        return None
    ok = ((np.abs(np.asarray(s, dtype=float)) < thresholds[0])
          & (np.abs(np.asarray(theta, dtype=float)) < thresholds[1])
          & (np.abs(np.asarray(theta_dot, dtype=float)) < thresholds[2]))
    if not ok[-1]:
        return None
    bad = np.nonzero(~ok)[0]
    first = 0 if bad.size == 0 else bad[-1] + 1
    if time[-1] - time[first] < hold - 1e-9:
        return None
    return float(time[first])
