"""
How long the best effort of an unrecoverable push may last.

The Commander's best effort (the saturated single bang towards capture) runs
until ``|S|`` is small; :class:`BestEffortLimit` ends it after
``best_effort_duration`` at most (the caller then resets the Commander, whose
LQR commands from there on).  A new push restarts the time.
"""

from typing import Optional

from hip_reflex.control.command import Command, Mode


class BestEffortLimit:
    """Time the UNRECOVERABLE commands of a push."""

    def __init__(self):
        self._since: Optional[float] = None  # [s]

    def start(self, stamp: float) -> None:
        """Start the time of a best effort at ``stamp`` [s]."""
        self._since = stamp

    def expired(self, cmd: Command, stamp: float, new_push: bool, duration: float) -> bool:
        """
        Return whether the best effort ``cmd`` (of the tick at ``stamp``) is over.

        Parameters
        ----------
        cmd : Command
            The tick's command; any mode but UNRECOVERABLE ends the timing.
        stamp : float
            The tick's time [s].
        new_push : bool
            The tick planned a push (its best effort starts now).
        duration : float
            Longest best effort [s].

        """
        if cmd.mode is not Mode.UNRECOVERABLE:
            self._since = None
            return False
        if self._since is None or new_push:
            self._since = stamp
        return stamp - self._since >= duration
