"""
The safe command sent while the sensors are STALE.

Without fresh sensor data no feedback is trustworthy, so the reflex neither
balances nor plans.  The safe command (the rule of ``hip_reflex.control.commander``):

* hips: 0 N m (a hip torque computed from old data can push the wrong way;
  zero cannot);
* knees: the gravity feed-forward of the virtual leg (paper Eq. 2 with
  tau = 0 and F_z = M g, no height feedback) on the last good estimate, or on
  the nominal standing pose (CoM at z0 over the foot) if there never was one.

The knees are not zeroed because the robot would fold onto them at once,
while the unforced LIPFM diverges only like e^{omega t} (1/omega = 0.2 s for
z0 = 0.4 m), so a short dropout is survivable and the LQR resumes from the
fresh state.  Any primitive in progress is dropped.
"""

from typing import Optional, Tuple

from hip_reflex.model.leg_kinematics import standing_pose
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.model.virtual_leg import HeightGains, joint_efforts

_NO_FEEDBACK = HeightGains(0.0, 0.0)


def safe_efforts(model: RobotModel, estimate: Optional[object] = None
                 ) -> Tuple[float, float, float, float]:
    """
    Return the STALE command [N m] in joint order (hip, knee, hip, knee).

    Parameters
    ----------
    model : RobotModel
        The robot.
    estimate : hip_reflex.estimation.estimator.EstimatedState, optional
        The last good estimate; None: the nominal standing pose.

    """
    if estimate is None:
        q_hip, q_knee = standing_pose(model)
        theta, x, z = 0.0, 0.0, model.com_height
    else:
        theta, q_hip, q_knee = estimate.theta, estimate.q_hip, estimate.q_knee
        x, z = estimate.x, estimate.z
    try:
        _, knee, _, _ = joint_efforts(model, 0.0, theta, q_hip, q_knee, x, z, 0.0,
                                      gains=_NO_FEEDBACK)
    except ValueError:  # CoM at or below the ground (fallen): nothing to hold
        knee = 0.0
    return 0.0, knee, 0.0, knee
