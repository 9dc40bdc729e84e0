"""
The managed life of every reflex node (``rclpy.lifecycle``).

:class:`ManagedNode` is the base of ``reflex_node`` and of the three stages
(``disturbance_classifier``, ``primitive_generator``, ``lqr_fallback``).  A
node computes and commands only while *active*; the transitions call hooks
the node overrides:

``configure``
    Nothing to allocate: every node builds and validates everything at
    construction (a refused parameter ends the process at start-up).
``activate``
    :meth:`ManagedNode.activated`: start commanding (the generator from the
    LQR holding balance: no primitive is in progress).
``deactivate``, ``shutdown`` (when active)
    :meth:`ManagedNode.deactivated`: stop commanding after one final safe
    command (hips 0 N m, knees the gravity feed-forward,
    :func:`hip_reflex.control.efforts.safe_efforts`) from the node that was
    commanding.
``cleanup``
    Back to *unconfigured*; nothing to release.

A node run by itself (standalone, or ``reflex_node``) has the lifecycle
services (``ros2 lifecycle get|set``) and the ``autostart`` parameter:
true (the default), it configures and activates itself at start-up.  The
stages inside ``reflex_node`` have no services of their own: ``reflex_node``
takes them through each of its transitions.
"""

from hip_reflex.param_spec import ParamSpec
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

#: The parameter of a node with its own lifecycle interface.
AUTOSTART = ParamSpec('autostart', True, 'Configure and activate by itself at start-up; '
                      'false: command nothing until `ros2 lifecycle set` configure and '
                      'activate', '-', read_only=True)


class ManagedNode(LifecycleNode):
    """
    A lifecycle node that commands only while active.

    Parameters
    ----------
    name : str
        Node name.
    managed_alone : bool
        True: the node has its own lifecycle services and the ``autostart``
        parameter; False: another node (``reflex_node``) drives its transitions.
    **kwargs
        Passed to ``rclpy.lifecycle.LifecycleNode``.

    """

    def __init__(self, name: str, managed_alone: bool = True, **kwargs):
        super().__init__(name, enable_communication_interface=managed_alone, **kwargs)
        self._active = False
        self._managed_alone = managed_alone
        if managed_alone:
            self.declare_parameter(AUTOSTART.name, AUTOSTART.default, AUTOSTART.descriptor())

    @property
    def active(self) -> bool:
        """Return whether the node computes and commands (lifecycle state *active*)."""
        return self._active

    def autostart(self) -> None:
        """Configure and activate now if this node manages itself and ``autostart`` is true."""
        if self._managed_alone and self.get_parameter(AUTOSTART.name).value:
            self.trigger_configure()
            self.trigger_activate()

    # ------------------------------------------------------------------ hooks
    def configured(self) -> None:
        """Run on ``configure`` (default: nothing)."""

    def activated(self) -> None:
        """Run on ``activate``, after the node became active (default: nothing)."""

    def deactivated(self, why: str) -> None:
        """Run on ``deactivate`` or ``shutdown``, after the node stopped being active."""

    def cleaned_up(self) -> None:
        """Run on ``cleanup`` (default: nothing)."""

    # ------------------------------------------------------------------ transitions
    def on_configure(self, state) -> TransitionCallbackReturn:
        """Configure: everything is built and validated at construction."""
        self.configured()
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        """Activate: compute and command from the next tick on."""
        self._active = True
        self.activated()
        return super().on_activate(state)

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        """Deactivate: one final safe command from the node that commanded, then none."""
        self._active = False
        self.deactivated('deactivated')
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        """Clean up: nothing to release (the node lives as long as the process)."""
        self.cleaned_up()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        """Shut down (the lifecycle transition): as deactivate if the node was active."""
        if self._active:
            self._active = False
            self.deactivated('shut down')
        return TransitionCallbackReturn.SUCCESS
