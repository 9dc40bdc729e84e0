"""
What the Commander returns each tick: the :class:`Mode` and the :class:`Command`.

A :class:`Command` is the whole output of one control tick (the total hip
torque, the four joint efforts, who commanded and why); :class:`Mode` names
who commands: the standing LQR, a primitive's follower, the best effort of an
unrecoverable push, or the safe command of stale sensors.
"""

from dataclasses import dataclass
import enum
from typing import Optional, Tuple


class Mode(str, enum.Enum):
    """Who commands the hip torque in a tick."""

    STANDING = 'STANDING'
    PRIMITIVE = 'PRIMITIVE'
    UNRECOVERABLE = 'UNRECOVERABLE'
    STALE = 'STALE'


#: The modes in which a push's follower or best effort, not the standing LQR, commands.
COMMANDING = (Mode.PRIMITIVE, Mode.UNRECOVERABLE)


@dataclass(frozen=True)
class Command:
    """
    The one command of a tick.

    Attributes
    ----------
    stamp : float
        Tick time [s].
    mode : Mode
        Who commanded.
    tau : float
        Total hip torque on the trunk [N m], ``|tau| <= tau_max``.
    efforts : tuple of 4 float
        Joint efforts [N m] in ``model.joint_names`` order.
    reason : str
        Why this mode (human-readable, for diagnostics).
    step_required : bool
        True in UNRECOVERABLE: hip torque alone cannot recover.
    primitive : hip_reflex.planning.primitives.Primitive or None
        The primitive being followed (PRIMITIVE mode).
    primitive_start : float or None
        Its start stamp [s].

    """

    stamp: float
    mode: Mode
    tau: float
    efforts: Tuple[float, float, float, float]
    reason: str
    step_required: bool = False
    primitive: Optional[object] = None
    primitive_start: Optional[float] = None

    @property
    def primitive_active(self) -> bool:
        """Return whether a primitive commands this tick."""
        return self.mode is Mode.PRIMITIVE
