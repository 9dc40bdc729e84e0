"""
Validation and hold-or-zero logic for joint effort commands (ROS-free).

The bridge receives ``std_msgs/Float64MultiArray`` effort commands in the
ros2_control ``JointGroupEffortController`` convention: ``data[i]`` is the
effort [N m] of ``joints[i]``. This module holds everything about those
commands that is not ROS: a message is accepted only if it has exactly one
finite value per joint; the last accepted command is held for at most
``command_timeout`` seconds, after which the efforts go to zero (a robot whose
controller went silent must not keep applying a stale torque).

Time is whatever monotonic clock the caller passes in; the bridge uses the
simulation time, so that the timeout means the same thing in ``realtime`` and
``lockstep`` mode.
"""

from dataclasses import dataclass
import math
from typing import Optional, Sequence

import numpy as np
from sim_bridge.errors import InvalidSimInput


class CommandRejected(InvalidSimInput):
    """An effort command was dropped; the message names the problem."""


@dataclass(frozen=True)
class CommandStatus:
    """
    Snapshot of the command filter for diagnostics.

    Attributes
    ----------
    efforts : numpy.ndarray
        Efforts to apply now, one per joint [N m] (zeros when none is valid).
    command_age : float or None
        Time since the last accepted command [s]; None if none was accepted
        since the last reset.
    timed_out : bool
        True if a command was accepted once but is older than the timeout.
    received : bool
        True if at least one command was accepted since the last reset.
    accepted_count : int
        Commands accepted since the filter was created.
    rejected_count : int
        Commands rejected since the filter was created.
    last_rejection : str
        Reason of the most recent rejection ('' if none).

    """

    efforts: np.ndarray
    command_age: Optional[float]
    timed_out: bool
    received: bool
    accepted_count: int
    rejected_count: int
    last_rejection: str


def validate_efforts(data: Sequence[float], joint_count: int) -> np.ndarray:
    """
    Check an effort command against the joint count.

    Parameters
    ----------
    data : sequence of float
        ``Float64MultiArray.data``: one effort per joint [N m].
    joint_count : int
        Number of joints the bridge drives.

    Returns
    -------
    numpy.ndarray
        A float copy of ``data`` with shape ``(joint_count,)``.

    Raises
    ------
    CommandRejected
        If the length differs from ``joint_count`` or a value is NaN or
        infinite; the message gives the length or the bad index and value.

    """
    try:
        efforts = np.array(data, dtype=float, copy=True).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise CommandRejected(f'effort command is not numeric: {exc}') from exc
    if efforts.size != joint_count:
        raise CommandRejected(
            f'effort command has {efforts.size} values, expected {joint_count} '
            f'(one per joint)')
    bad = np.flatnonzero(~np.isfinite(efforts))
    if bad.size:
        index = int(bad[0])
        raise CommandRejected(
            f'effort command data[{index}] = {float(efforts[index])} is not finite '
            f'({bad.size} non-finite value(s))')
    return efforts


class CommandFilter:
    """
    Accept valid effort commands and hold the last one for a bounded time.

    Parameters
    ----------
    joint_count : int
        Number of joints (length every command must have), >= 1.
    command_timeout : float
        Longest time a command is held [s], > 0 and finite.

    Raises
    ------
    ValueError
        If ``joint_count`` or ``command_timeout`` is out of range.

    """

    def __init__(self, joint_count: int, command_timeout: float):
        if int(joint_count) != joint_count or joint_count < 1:
            raise ValueError(f'joint_count must be an integer >= 1, got {joint_count!r}')
        self._joint_count = int(joint_count)
        self.command_timeout = command_timeout
        self._accepted_count = 0
        self._rejected_count = 0
        self._last_rejection = ''
        self.reset()

    @property
    def joint_count(self) -> int:
        """Return the number of joints each command must cover."""
        return self._joint_count

    @property
    def command_timeout(self) -> float:
        """Return the longest time a command is held [s]."""
        return self._command_timeout

    @command_timeout.setter
    def command_timeout(self, value: float) -> None:
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or not math.isfinite(value) or value <= 0.0):
            raise ValueError(f'command_timeout must be finite and > 0 s, got {value!r}')
        self._command_timeout = float(value)

    def reset(self) -> None:
        """
        Forget the held command (efforts zero until the next command).

        The accepted and rejected counters keep counting across resets.
        """
        self._efforts = np.zeros(self._joint_count)
        self._received_at: Optional[float] = None

    def submit(self, data: Sequence[float], now: float) -> np.ndarray:
        """
        Offer a command received at time ``now`` [s].

        Parameters
        ----------
        data : sequence of float
            One effort per joint [N m].
        now : float
            Current time [s] on the caller's clock.

        Returns
        -------
        numpy.ndarray
            The accepted efforts.

        Raises
        ------
        CommandRejected
            If the command is invalid (see :func:`validate_efforts`); the held
            command is left as it was and the rejection is counted.

        """
        try:
            efforts = validate_efforts(data, self._joint_count)
        except CommandRejected as exc:
            self._rejected_count += 1
            self._last_rejection = str(exc)
            raise
        self._efforts = efforts
        self._received_at = float(now)
        self._accepted_count += 1
        return efforts.copy()

    def command_age(self, now: float) -> Optional[float]:
        """Return the time since the last accepted command [s], or None if none."""
        if self._received_at is None:
            return None
        return float(now) - self._received_at

    def timed_out(self, now: float) -> bool:
        """Return True if a command was accepted but is older than the timeout."""
        age = self.command_age(now)
        return age is not None and age > self._command_timeout

    def efforts(self, now: float) -> np.ndarray:
        """
        Return the efforts to apply at time ``now`` [N m].

        The last accepted command while it is at most ``command_timeout`` old,
        zeros otherwise (and before the first command).
        """
        age = self.command_age(now)
        if age is None or age > self._command_timeout:
            return np.zeros(self._joint_count)
        return self._efforts.copy()

    def status(self, now: float) -> CommandStatus:
        """Return a :class:`CommandStatus` snapshot at time ``now``."""
        return CommandStatus(
            efforts=self.efforts(now),
            command_age=self.command_age(now),
            timed_out=self.timed_out(now),
            received=self._received_at is not None,
            accepted_count=self._accepted_count,
            rejected_count=self._rejected_count,
            last_rejection=self._last_rejection,
        )
