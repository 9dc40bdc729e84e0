"""
From the Commander's hip torque to the four joint efforts of its command.

Hips ``-tau/2`` each and the knees from the virtual-leg height hold
(:func:`hip_reflex.model.virtual_leg.joint_efforts`); with the CoM at or below
the ground (fallen) there is no meaningful height hold and the knees get none.
:data:`NO_FEEDBACK` are the height-hold gains of the knees' gravity
feed-forward alone (the STALE safe command).
"""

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
