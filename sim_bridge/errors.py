"""
The exceptions of sim_bridge.

:class:`SimBridgeError` is the base of every exception the simulator raises
on purpose; :class:`InvalidSimInput` (also a :class:`ValueError`) is bad
input: a configuration value, a command, a message, a plant argument.  The
message names the value.  Each module's own error subclasses it.
"""

__all__ = ['InvalidSimInput', 'SimBridgeError']


class SimBridgeError(Exception):
    """Base of every exception sim_bridge raises on purpose."""


class InvalidSimInput(SimBridgeError, ValueError):
    """Bad input to the simulator: malformed, non-finite or out of range (named)."""
