"""
The Commander of a node whose settings change at run time, and its online identifier.

:class:`CommanderKeeper` hands out the Commander for each tick.  A change of
the settings (or of the linked LQR gain and weights) builds a new Commander,
but only between pushes: never while the running one is in a primitive or a
best effort (it is checked again on the next tick).  The online identifier
outlives the Commanders; it is made afresh when the LIPFM or an adaptation
setting changes.  Standalone (no linked LQR that could follow a re-designed
gain) the identification is off.
"""

from dataclasses import replace

from hip_reflex.control.command import COMMANDING
from hip_reflex.control.commander import Commander, CommanderConfig
from hip_reflex.estimation.adaptation import TorqueGainIdentifier


class CommanderKeeper:
    """
    Build the Commander when the settings change, between pushes only.

    Parameters
    ----------
    standalone : bool
        True: the identification is off whatever the settings say.

    """

    def __init__(self, standalone: bool):
        self._standalone = standalone
        self._identifier = None
        self._identifier_key = None
        self.identifier_builds = 0  #: how many identifiers were made (a new one restarts counts)
        self._commander = None
        self._commander_key = None
        self._built_from = (None, None)  # (settings, LQR config) the Commander is up to date with

    @property
    def commander(self):
        """Return the current Commander (None before the first :meth:`commander_for`)."""
        return self._commander

    @property
    def identifier(self):
        """Return the online torque-gain estimator (None: off)."""
        return self._identifier

    def commander_for(self, settings, config: CommanderConfig, model, lipfm,
                      lqr=None) -> Commander:
        """
        Return the Commander for this tick; rebuild it (between pushes only) if needed.

        Parameters
        ----------
        settings : object
            The frozen settings ``config``, ``model`` and ``lipfm`` come from;
            the same object (and the same ``lqr``) means nothing changed.
        config : CommanderConfig
            The Commander's settings (its gain and weights unless ``lqr`` is given).
        model : hip_reflex.model.robot_model.RobotModel
            The robot.
        lipfm : hip_reflex.model.lipfm.LipfmParams
            The configured LIPFM.
        lqr : object, optional
            The linked LQR's config: its ``gain`` K and weights ``q``, ``r``.

        """
        if self._commander is not None and self._built_from[0] is settings \
                and self._built_from[1] is lqr:
            return self._commander  # nothing changed (frozen configs: identity suffices)
        gain, weights = config.lqr_gain, config.lqr_weights
        if lqr is not None:
            gain, weights = tuple(lqr.gain), (tuple(lqr.q), lqr.r)
        adaptation = config.adaptation
        if self._standalone and adaptation.enabled:
            adaptation = replace(adaptation, enabled=False)
        key = (lipfm, adaptation)
        if key != self._identifier_key:  # a new model or settings: identify afresh
            self._identifier_key = key
            self._identifier = TorqueGainIdentifier(lipfm, adaptation) \
                if adaptation.enabled else None
            self.identifier_builds += 1
        changed = self._commander_key is None or settings is not self._commander_key[0] \
            or (gain, weights, self._identifier) != self._commander_key[1:]
        if self._commander is None or (changed and self._commander.mode not in COMMANDING):
            cfg = CommanderConfig(**{**config.__dict__, 'lqr_gain': gain,
                                     'lqr_weights': weights, 'adaptation': adaptation})
            self._commander = Commander(model, cfg, lipfm, identifier=self._identifier)
            self._commander_key = (settings, gain, weights, self._identifier)
            changed = False
        if not changed:  # else a push is running: check again next tick
            self._built_from = (settings, lqr)
        return self._commander
