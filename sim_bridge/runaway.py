"""
The runaway guard: when a simulated state is a numerical blow-up, not a robot.

PyBullet can blow up after a fall (a contact solved badly launches the body);
:func:`runaway_reason` names such a state so that the bridge resets the robot
instead of publishing it.
"""

import math

from sim_bridge.observation import GroundTruth

#: A state beyond these is a numerical blow-up, not a robot: |CoM velocity| [m/s] and
#: CoM height [m] (the robot stands at 0.4 m; no push of it comes near either).
RUNAWAY_SPEED = 10.0
RUNAWAY_HEIGHT = 2.0


def runaway_reason(truth: GroundTruth, max_speed: float = RUNAWAY_SPEED,
                   max_height: float = RUNAWAY_HEIGHT) -> str:
    """
    Return why ``truth`` is a runaway simulation state, or '' if it is not.

    Runaway: a non-finite CoM position, velocity, pitch or rate, a CoM speed
    above ``max_speed`` [m/s], or a CoM higher than ``max_height`` [m]
    (PyBullet can blow up after a fall: a contact solved badly launches the
    body; nothing physical moves this robot that fast or that high).
    """
    values = (*truth.com_position_world, *truth.com_velocity_world, truth.trunk_pitch,
              truth.trunk_pitch_rate)
    if not all(math.isfinite(float(v)) for v in values):
        return f'non-finite state {[float(v) for v in values]}'
    vx, vy, vz = (float(v) for v in truth.com_velocity_world)
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    if speed > max_speed:
        return f'CoM speed {speed:.3g} m/s > {max_speed:g} m/s'
    height = float(truth.com_position_world[2])
    if height > max_height:
        return f'CoM height {height:.3g} m > {max_height:g} m'
    return ''
