"""
The Commander's model gate: the identified torque gains, whether to trust them, the gain.

:class:`ModelGate` feeds the online identifier
(:class:`hip_reflex.estimation.adaptation.TorqueGainIdentifier`) with the
ticks that show the LIPFM's response to the commanded torque and acts on
what it identifies.  While the identified ``a`` and ``c`` are within
``model_tolerance`` of the configured model, that model and the configured
gain are used (the estimate scatters by a few per cent on the nominal robot;
following it only detuned the LQR: docs/robustness.md).  Beyond it the gate
is closed: the LQR is re-designed for the identified model (applied in steps
of ``min_change``) and the Commander plans no closed-loop primitive (the
time-optimal bangs amplify a model error; the re-designed LQR does not need
the model to be exact).
"""

from typing import Optional, Sequence, Tuple

from hip_reflex.control.control_defaults import lqr_gain as design_gain
from hip_reflex.estimation.adaptation import TorqueGainIdentifier
from hip_reflex.model.lipfm import LipfmParams


class ModelGate:
    """
    Identified model, trust in it, and the LIPFM and LQR gain to use.

    Parameters
    ----------
    identifier : TorqueGainIdentifier or None
        The online identifier (None: adaptation off, the gate stays open on
        the configured model).
    params : LipfmParams
        The configured LIPFM.
    gain : sequence of 4 float
        The configured LQR gain.
    lqr_weights : tuple (q, r) or None
        LQR weights with which the gain is re-designed for an identified model
        that is off beyond the tolerance; None: the gain is kept.
    com_height : float
        Standing CoM height [m]: only ticks within ``height_band`` of it feed
        the identifier.

    """

    def __init__(self, identifier: Optional[TorqueGainIdentifier], params: LipfmParams,
                 gain: Sequence[float], lqr_weights: Optional[Tuple[Sequence[float], float]],
                 com_height: float):
        self._identifier = identifier
        self._configured = params
        self._configured_gain = gain
        self._weights = lqr_weights
        self._com_height = com_height
        self._used_ratios = (1.0, 1.0, 1.0)
        self.params = params  #: the LIPFM in use
        self.gain = gain  #: the LQR gain in use
        self.trusted = True  #: False while the identified model is off beyond the tolerance
        self.untrusted_reason = ''  #: why the gate closed (the last time it did)

    @property
    def identifier(self) -> Optional[TorqueGainIdentifier]:
        """Return the online torque-gain estimator (None: adaptation off)."""
        return self._identifier

    def pause(self, stamp: float) -> None:
        """Pause the identification at a push (its force is no torque gain)."""
        self._identifier.pause(stamp)

    def observe(self, state, tau: float, corrected) -> bool:
        """
        Feed one tick to the identifier; return True if a window was fitted.

        ``state`` None: the tick may not be fed (stale, best effort, not
        finite); a state off the standing height (settling at start-up, on the
        ground) is not fed either.  A tick not fed interrupts the windows.
        ``tau`` [N m] is the torque that turns the flywheel and ``corrected``
        the LIPFM state ``(x, x_dot, theta, theta_dot)`` about the CoM (the
        payload estimate's hold taken off the command, its correction of the
        state; :mod:`hip_reflex.control.payload`): a payload is not a torque
        gain.
        """
        ident = self._identifier
        if state is not None and abs(state.z - self._com_height) <= ident.config.height_band:
            return ident.update(state.stamp, tuple(corrected), tau)
        ident.interrupt()  # no window may span a tick that was not fed
        return False

    def adapt(self) -> bool:
        """
        Act on the identified model; return True if :attr:`params` and :attr:`gain` were set.

        Trusted: the configured model and gain.  Off beyond ``model_tolerance``:
        the identified model, and the gain re-designed for it (kept if there
        are no weights or no stabilising design).
        """
        ident = self._identifier
        cfg = ident.config
        ratios = ident.ratios
        departure = ident.departure
        trusted = ident.significant_departure <= cfg.model_tolerance
        target = (1.0, 1.0, 1.0) if trusted else ratios
        changed = False
        if max(abs(a / b - 1.0) for a, b in zip(target, self._used_ratios)) > cfg.min_change \
                or (trusted and self._used_ratios != target):
            self._used_ratios = target
            changed = True
            if trusted:
                self.params, self.gain = self._configured, self._configured_gain
            else:
                self.params = ident.params()
                if self._weights is not None:
                    q, r = self._weights
                    try:
                        self.gain = design_gain(self.params, q, r)
                    except ValueError:  # no stabilising design (cannot happen in the bounds)
                        pass
        if not trusted and self.trusted:
            sigma_a, sigma_c = ident.standard_errors
            self.untrusted_reason = (
                f'identified model off by {departure:.1%} (a x{ratios[0]:.3f} +- '
                f'{sigma_a:.3f}, c x{ratios[1]:.3f} +- {sigma_c:.3f}) > model_tolerance '
                f'{cfg.model_tolerance:.1%}')
        self.trusted = trusted
        return changed
