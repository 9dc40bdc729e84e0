"""
Parameters and derived objects every reflex node shares.

The robot model (``ROBOT_SPECS``), the controller's LIPFM model
(``lipfm.*``), the knee height-hold gains, the capture margin below which the
diagnostics warn, and the tick settings are declared by every node;
``config/reflex.yaml`` sets them once under ``/**``.

The LIPFM model of the controller (detector, planner, LQR design) follows the
robot model: its rigid LIPFM (``RobotModel.lipfm_params()``: whole-body mass,
CoM height, trunk inertia, tau_max, gravity) scaled by ``lipfm.mass_scale``,
``lipfm.com_height_scale`` and ``lipfm.inertia_scale``
(``hip_reflex.control.control_defaults.effective_lipfm``).  The default
factors are the ones identified on the simulated SEA biped
(``control_defaults.IDENTIFIED_SCALE``, docs/control.md); a user puts their
own robot's identified factors in YAML.  So one change of the robot model
reaches the controller's LIPFM too.
"""

from dataclasses import dataclass
import math
from typing import Any, Mapping, Optional, Tuple

from hip_reflex.control.control_defaults import effective_lipfm, IDENTIFIED_SCALE
from hip_reflex.control.payload import PayloadConfig
from hip_reflex.estimation.imu_frame import mounting_quaternion
from hip_reflex.model.lipfm import LipfmParams
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.model.virtual_leg import HeightGains
from hip_reflex.nodes.params import (ParameterRejected, ParamSpec, robot_model_from, ROBOT_SPECS,
                                     tick_config_from, TICK_SPECS, TickConfig)

#: The IMU frame the nodes expect by default (the simulated biped's ``imu_link``).
DEFAULT_IMU_FRAME = 'imu_link'

#: The controller's LIPFM as factors on the robot model's (defaults: identified on the
#: simulated SEA biped).
LIPFM_SPECS: Tuple[ParamSpec, ...] = (
    ParamSpec('lipfm.mass_scale', IDENTIFIED_SCALE[0], 'Effective LIPFM mass m over the '
              "robot's whole-body mass (identified; 1: the rigid model)", '-', 0.2, 5.0),
    ParamSpec('lipfm.com_height_scale', IDENTIFIED_SCALE[1], 'Effective LIPFM CoM height z0 '
              '(omega = sqrt(g / z0)) over com_height (identified)', '-', 0.2, 5.0),
    ParamSpec('lipfm.inertia_scale', IDENTIFIED_SCALE[2], 'Effective LIPFM trunk pitch '
              'inertia J over trunk_inertia (identified)', '-', 0.2, 5.0),
)

SHARED_SPECS: Tuple[ParamSpec, ...] = ROBOT_SPECS + LIPFM_SPECS + (
    ParamSpec('height_hold.stiffness', 400.0, 'CoM height hold stiffness k_p of '
              'F_z = M (g + k_p (z0 - z) - k_d z_dot)', '1/s^2', 0.0, 1.0e5),
    ParamSpec('height_hold.damping', 40.0, 'CoM height hold damping k_d', '1/s', 0.0, 1.0e4),
    ParamSpec('payload.enabled', False, 'Standing law: observe an unmodelled payload '
              '(the CoM offset and the torque that holds the trunk) and stand, detect and '
              'plan about it; needs a robot that starts at rest; the same in every node '
              'that commands (hip_reflex.control.payload)', '-'),
    ParamSpec('payload.bandwidth', PayloadConfig().bandwidth, 'Payload estimate: the '
              "hold torque observer's double pole -p", '1/s', 0.5, 100.0),
    ParamSpec('payload.offset_bandwidth', PayloadConfig().offset_bandwidth, 'Payload '
              'estimate: the bandwidth of the CoM offset in the Kalman filter on the angular '
              'momentum about the feet', '1/s', 0.05, 20.0),
    ParamSpec('payload.inertia_ratio_error', PayloadConfig().inertia_ratio_error,
              "Payload estimate: the relative uncertainty of the model's J / (m z0); the "
              'angular momentum is trusted less by that much while the trunk turns (0: the '
              'model is exact)', '-', 0.0, 5.0),
    ParamSpec('margin_warn', 0.2, 'Capture margin 1 - |S0|/Phi below which a push is '
              'reported as WARN', '-', 0.0, 1.0),
    ParamSpec('imu.frame_id', DEFAULT_IMU_FRAME, 'frame_id of /imu/data; a sample in another '
              "frame is rejected (wrong_frame); '': not checked", '-'),
    ParamSpec('imu.mounting_rpy', [0.0, 0.0, 0.0], 'Roll, pitch, yaw (ZYX) of the IMU '
              'frame in the trunk frame (x forward, y left, z up)', 'rad', -math.pi, math.pi,
              length=3),
) + TICK_SPECS


@dataclass(frozen=True)
class SharedConfig:
    """
    The frozen shared configuration.

    Attributes
    ----------
    model : RobotModel
        Masses, lengths, limits, joint names.
    lipfm : LipfmParams
        The controller's LIPFM: the robot model's scaled by ``lipfm.*_scale``.
    height_gains : HeightGains
        Knee height-hold gains.
    payload : PayloadConfig
        The standing law's payload estimate.
    margin_warn : float
        WARN threshold on the capture margin [-].
    tick : TickConfig
        Rate bound and sensor timeout.
    imu_frame_id : str
        The expected ``frame_id`` of ``/imu/data`` (``''``: not checked).
    imu_mounting : tuple of 4 float or None
        Quaternion of the IMU frame in the trunk frame (None: the same frame).

    """

    model: RobotModel
    lipfm: LipfmParams
    height_gains: HeightGains
    margin_warn: float
    tick: TickConfig
    imu_frame_id: str = DEFAULT_IMU_FRAME
    imu_mounting: Optional[Tuple[float, float, float, float]] = None
    payload: PayloadConfig = PayloadConfig()


def shared_config_from(values: Mapping[str, Any]) -> SharedConfig:
    """Build the :class:`SharedConfig`; raise ParameterRejected naming the parameter."""
    model = robot_model_from(values)
    try:
        lipfm = effective_lipfm(model, (values['lipfm.mass_scale'],
                                        values['lipfm.com_height_scale'],
                                        values['lipfm.inertia_scale']))
    except ValueError as exc:
        raise ParameterRejected(f'lipfm: {exc}') from exc
    gains = HeightGains(float(values['height_hold.stiffness']),
                        float(values['height_hold.damping']))
    roll, pitch, yaw = (float(v) for v in values['imu.mounting_rpy'])
    return SharedConfig(model=model, lipfm=lipfm, height_gains=gains,
                        margin_warn=float(values['margin_warn']),
                        tick=tick_config_from(values),
                        imu_frame_id=str(values['imu.frame_id']),
                        imu_mounting=mounting_quaternion(roll, pitch, yaw),
                        payload=PayloadConfig(enabled=bool(values['payload.enabled']),
                                              bandwidth=float(values['payload.bandwidth']),
                                              offset_bandwidth=float(
                                                  values['payload.offset_bandwidth']),
                                              inertia_ratio_error=float(
                                                  values['payload.inertia_ratio_error'])))
