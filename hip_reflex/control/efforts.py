"""
From a hip torque to the four joint efforts of a command, and the safe command.

Hips ``-tau/2`` each and the knees from the virtual-leg height hold
(:func:`hip_reflex.model.virtual_leg.joint_efforts`); with the CoM at or below
the ground (fallen) there is no meaningful height hold and the knees get none.
The safe command (:func:`safe_efforts`: sensors STALE, the reflex stopping)
is zero hip torque and the knees' gravity feed-forward alone
(:data:`NO_FEEDBACK`) on the last good estimate, or on the nominal standing
pose (:func:`nominal_state`) if there never was one.  The Commander and the
nodes use these functions, and no other copy of the law.
"""

from hip_reflex.estimation.estimator import EstimatedState
from hip_reflex.model.leg_kinematics import com_position, standing_pose
from hip_reflex.model.virtual_leg import HeightGains, joint_efforts

#: Height-hold gains without feedback: the knees' gravity feed-forward ``F_z = M g`` only.
NO_FEEDBACK = HeightGains(0.0, 0.0)


def command_efforts(model, tau: float, state, gains: HeightGains):
    """
    Return the joint efforts [N m] (``model.joint_names`` order) for hip torque ``tau``.

    Parameters
    ----------
    model : hip_reflex.model.robot_model.RobotModel
        The robot.
    tau : float
        Total hip torque on the trunk [N m].
    state : hip_reflex.estimation.estimator.EstimatedState
        The state the knees' height hold acts on.
    gains : HeightGains
        Knee height-hold gains.

    """
    try:
        return joint_efforts(model, tau, state.theta, state.q_hip, state.q_knee,
                             state.x, state.z, state.z_dot, gains=gains)
    except ValueError:
        # CoM at or below the ground (fallen): no meaningful height hold.
        hip = -tau / model.leg_count
        return hip, 0.0, hip, 0.0


def nominal_state(model) -> EstimatedState:
    """Return the robot standing still in its nominal pose (``theta = 0``, at rest)."""
    q_hip, q_knee = standing_pose(model)
    x, z_foot = com_position(model, 0.0, q_hip, q_knee)
    return EstimatedState(stamp=0.0, x=x, x_dot=0.0, theta=0.0, theta_dot=0.0,
                          z=z_foot + model.foot_radius, z_dot=0.0, q_hip=q_hip, q_knee=q_knee)


def safe_efforts(model, state=None):
    """
    Return the safe command [N m]: hips 0, knees the gravity feed-forward.

    On ``state`` (the last good estimate), or on :func:`nominal_state` if None.
    """
    return command_efforts(model, 0.0, nominal_state(model) if state is None else state,
                           NO_FEEDBACK)
