"""
Default model and LQR of the closed-loop reflex: the deployed values.

* :data:`IDENTIFIED` holds the effective LIPFM parameters of the simulated SEA
  biped identified by :mod:`hip_reflex.estimation.identification` (``scripts/identify_sim.py``;
  numbers and residuals in docs/control.md).  They differ from the nominal
  ``RobotModel().lipfm_params()`` because the legs (1.8 kg of 21.8 kg) swing
  with the trunk and the foot rolls.  :data:`IDENTIFIED_SCALE` is that
  difference as factors, and :func:`effective_lipfm` applies them to any
  robot model: the nodes' LIPFM follows their robot model.
* :data:`TORQUE_HEADROOM`, :data:`THETA_MAX` and :data:`MU` are the
  planner's margins the nodes and the no-ROS runner deploy (one place:
  ``test_nodes_params`` checks the YAML and the node parameters against
  them).
* :data:`TUNED_Q` and :data:`TUNED_R` are the LQR weights found by the search
  of ``benchmarks/search_lqr.py`` (best recovery time without falling on the
  paper's scenarios, docs/control.md); the tuned LQR is both the baseline and
  the tail after a primitive.

"""

import math

from hip_reflex.control.lqr import design_lqr
from hip_reflex.model.lipfm import LipfmParams
from hip_reflex.model.robot_model import RobotModel
import numpy as np

__all__ = ['effective_lipfm', 'IDENTIFIED', 'IDENTIFIED_DELAY', 'IDENTIFIED_SCALE',
           'lipfm_scale', 'MU', 'THETA_MAX', 'TORQUE_HEADROOM', 'TUNED_Q', 'TUNED_R', 'lqr_gain',
           'tuned_gain']

#: The effective LIPFM of the simulated SEA biped (``scripts/identify_sim.py``:
#: m = 22.0397 kg, z0 = 0.40993 m, J = 1.6119 kg m^2 for the nominal 21.8 kg,
#: 0.4 m, 1.6 kg m^2) as factors on the rigid LIPFM of the robot model
#: (``RobotModel.lipfm_params()``): (mass, com_height, inertia) [-].
IDENTIFIED_SCALE = (1.0109954, 1.024825, 1.0074375)


def effective_lipfm(model: RobotModel, scale=IDENTIFIED_SCALE) -> LipfmParams:
    """
    Return the controller's LIPFM of a robot model: its rigid LIPFM scaled.

    ``m = s_m M``, ``z0 = s_z z_CoM``, ``J = s_J J_trunk`` with the robot
    model's whole-body mass ``M``, CoM height and trunk pitch inertia
    (:meth:`RobotModel.lipfm_params`, the LIPFM of paper Eq. 1-3); ``tau_max``
    and ``g`` are the model's.  The default factors are the simulated SEA
    biped's (:data:`IDENTIFIED_SCALE`): for ``RobotModel()`` this is
    :data:`IDENTIFIED`.

    Parameters
    ----------
    model : RobotModel
        Masses, lengths and limits.
    scale : tuple of 3 float
        ``(s_m, s_z, s_J)``, each finite and > 0 [-].

    Raises
    ------
    ValueError
        If ``scale`` is not three finite positive numbers.

    """
    values = tuple(scale)
    if len(values) != 3 or any(isinstance(v, bool) or not math.isfinite(float(v))
                               or float(v) <= 0.0 for v in values):
        raise ValueError(f'scale must be 3 finite numbers > 0 (mass, com_height, inertia), '
                         f'got {scale!r}')
    rigid = model.lipfm_params()
    s_m, s_z, s_j = (float(v) for v in values)
    return LipfmParams(mass=s_m * rigid.mass, com_height=s_z * rigid.com_height,
                       inertia=s_j * rigid.inertia, tau_max=rigid.tau_max,
                       gravity=rigid.gravity)


def lipfm_scale(identified: LipfmParams, model: RobotModel):
    """
    Return the factors ``(s_m, s_z, s_J)`` that turn ``model``'s LIPFM into ``identified``.

    The inverse of :func:`effective_lipfm`: an identified LIPFM (mass, CoM
    height, inertia) over the robot model's rigid one; what goes into the
    ``lipfm.*_scale`` parameters.
    """
    rigid = model.lipfm_params()
    return (identified.mass / rigid.mass, identified.com_height / rigid.com_height,
            identified.inertia / rigid.inertia)


#: Effective LIPFM of the simulated SEA biped, :data:`IDENTIFIED_SCALE` on
#: ``RobotModel()``: ``omega = sqrt(g / com_height)``, torque gain
#: ``1 / (mass com_height)``, ``inertia``.  ``tau_max`` is the hip limit, not identified.
IDENTIFIED = effective_lipfm(RobotModel())

#: Effective delay of the hip torque behind the command [s] (identified with
#: the parameters; the SEA's lag, docs/simulation.md).
IDENTIFIED_DELAY = 0.003

#: Tuned LQR state weights on ``(x, x_dot, theta, theta_dot)``.
TUNED_Q = (68.93, 33.58, 915.8, 67.98)

#: Tuned LQR torque weight.
TUNED_R = 1.0

#: Fraction ``kappa`` of ``tau_max`` the deployed reflex plans its primitives with
#: (the rest is feedback headroom; ``CommanderConfig`` alone plans with all of it).
TORQUE_HEADROOM = 0.85
#: The deployed planner's trunk pitch limit [rad] (the simulated biped falls at 1.4 rad).
THETA_MAX = 1.25
#: The deployed planner's friction coefficient [-] (the simulated foot's, docs/simulation.md).
MU = 0.8


def lqr_gain(params, q, r):
    """
    Return the continuous LQR gain ``K`` of ``tau = -K s`` for the LIPFM (paper Eq. 39).

    The weights of the tuned search, designed by the one LQR designer,
    :func:`hip_reflex.control.lqr.design_lqr` (``K = R^-1 B^T P``, ``P``
    from the continuous algebraic Riccati equation).

    Parameters
    ----------
    params : LipfmParams
        Model parameters.
    q : sequence of 4 or 5 float
        Diagonal of ``Q`` (weights on ``x, x_dot, theta, theta_dot``), each >= 0;
        a fifth entry ``q_S`` adds ``q_S v v^T`` with ``v = (omega, 1, 0, 0)``,
        a weight on the stable offset ``S = omega x + x_dot``, the quantity the
        recovery test measures (the stable mode needs no weight).
    r : float
        Torque weight ``R`` > 0.

    Returns
    -------
    tuple of 4 float
        ``K`` [N, N s, N m, N m s].

    Raises
    ------
    ValueError
        If ``q`` is not 4 or 5 finite non-negative numbers, ``r`` is not
        finite > 0, or ``params`` is not a :class:`LipfmParams`.

    """
    if not isinstance(params, LipfmParams):
        raise ValueError(f'params must be a LipfmParams, got {params!r}')
    q = np.asarray(q, dtype=float).ravel()
    if q.shape not in ((4,), (5,)) or not np.all(np.isfinite(q)) or np.any(q < 0.0):
        raise ValueError(f'q must be 4 or 5 finite numbers >= 0, got {q!r}')
    if isinstance(r, bool) or not math.isfinite(float(r)) or float(r) <= 0.0:
        raise ValueError(f'r must be finite and > 0, got {r!r}')
    weights = np.diag(q[:4])
    if q.size == 5:  # weight on the stable offset S = omega x + x_dot (paper Eq. 6)
        v = np.array([params.omega, 1.0, 0.0, 0.0])
        weights = weights + q[4] * np.outer(v, v)
    return tuple(float(k) for k in design_lqr(params, weights, float(r)))


def tuned_gain(params=IDENTIFIED):
    """Return the tuned LQR gain (:data:`TUNED_Q`, :data:`TUNED_R`) for ``params``."""
    return lqr_gain(params, TUNED_Q, TUNED_R)
