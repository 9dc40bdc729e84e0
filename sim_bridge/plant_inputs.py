"""
Checks of what is given to the simulated biped: commands, disturbances, reset states.

Every malformed value raises :class:`PlantInputError` with a message that
names it, before anything reaches PyBullet.
"""

import math

import numpy as np
from sim_bridge.errors import InvalidSimInput


class PlantInputError(InvalidSimInput):
    """A command or disturbance given to the plant is malformed."""


def finite_vector(name: str, value, length: int) -> np.ndarray:
    """Return ``value`` as a float array of shape ``(length,)``, all finite."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PlantInputError(f'{name} must be numeric, got {value!r}') from exc
    if arr.shape != (length,):
        raise PlantInputError(
            f'{name} must have shape ({length},), got shape {arr.shape} ({value!r})')
    bad = np.nonzero(~np.isfinite(arr))[0]
    if bad.size:
        raise PlantInputError(f'{name}[{bad[0]}] is not finite: {arr[bad[0]]!r}')
    return arr


def finite_scalar(name: str, value) -> float:
    """Return ``value`` as a finite float."""
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise PlantInputError(f'{name} must be a number, got {value!r}') from exc
    if not math.isfinite(out):
        raise PlantInputError(f'{name} must be finite, got {value!r}')
    return out


def effort_command(joint_efforts, joint_names) -> list:
    """Return the four joint efforts as a list of finite floats (``joint_names`` order)."""
    try:
        cmd = np.asarray(joint_efforts, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PlantInputError(f'joint_efforts must be numeric, got {joint_efforts!r}') \
            from exc
    if cmd.shape != (4,):
        raise PlantInputError(
            f'joint_efforts must have 4 entries {joint_names}, got shape {cmd.shape}')
    cmd_list = cmd.tolist()
    if not all(math.isfinite(v) for v in cmd_list):
        i = next(i for i, v in enumerate(cmd_list) if not math.isfinite(v))
        raise PlantInputError(
            f'joint_efforts[{i}] ({joint_names[i]}) is not finite: {cmd_list[i]!r}')
    return cmd_list
