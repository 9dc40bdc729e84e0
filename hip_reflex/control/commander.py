"""
The single commander as a pure state machine: one command per tick.

:class:`Commander` is ticked at the control rate with the current time, the
latest estimate and (when the detector fired) a :class:`DisturbanceEvent`.
Every tick returns exactly one :class:`Command`: one total hip torque ``tau``
[N m] on the trunk, the four joint efforts (hips ``-tau/2`` each, knees from
the virtual-leg height hold, :mod:`hip_reflex.control.efforts`), the mode and a
human-readable reason.  Modes:

``STANDING``
    Saturated LQR, ``tau = tau_h + clip(-K s, +-(tau_max - |tau_h|))`` with
    ``s = (x, x_dot, theta, theta_dot)`` corrected by the payload estimate
    and ``tau_h`` the torque that holds the payload's weight
    (:mod:`hip_reflex.control.payload`, ``payload``; off: the plain LQR);
    the detector, the followers and the identification see the same
    corrected CoM.  ``K`` from :func:`hip_reflex.control.lqr.design_lqr`.
``PRIMITIVE``
    A push was detected and the follower of ``controller``
    (:data:`hip_reflex.control.followers.FOLLOWERS`) commands.  With
    ``'closed_loop'`` (default; also ``'tracking'``, ``'replan'``) a
    closed-loop follower of :mod:`hip_reflex.control.replanner` commands each
    tick (tracking or re-planning, residual stages, pitch guard) until its
    state-based hand-over; the LQR then acts on the deviation from the stable
    orbit (:mod:`hip_reflex.control.orbit_tail`), and a new push or ``|S| >
    reenter_s`` re-plans.  With ``'open_loop'`` (the paper) or ``'pratt'``: a
    primitive planned from the event's frozen state, played as the mean torque
    over each tick and handed over within the tick where it ends
    (:mod:`hip_reflex.control.open_loop`).  An event during a primitive
    re-plans from the event's (current) state.
``UNRECOVERABLE``
    ``|S0| >= Phi`` or no admissible primitive: best effort, the saturated
    single bang towards capture ``tau = sgn(S) tau_max`` from the current
    ``S``, with ``step_required = True``.  Left for ``STANDING`` once ``|S|``
    falls below ``unrecoverable_exit_s``; a new event re-plans.
``STALE``
    No estimate yet, or its older input is more than ``sensor_timeout`` old:
    zero hip torque and the knees' gravity feed-forward on the last good
    state (:mod:`hip_reflex.control.sensor_guard` says why); any primitive in
    progress is dropped.

With online identification (``adaptation``) the model gate
(:mod:`hip_reflex.control.model_gate`) re-designs the LQR for the identified
model and keeps the closed-loop followers out while it is off the configured
one, and the first push waits for the identification
(:mod:`hip_reflex.control.cold_start`).

The output is always finite, ``|tau| <= tau_max`` and every effort within its
joint limit.
"""

from dataclasses import replace
import math
from typing import Optional, Tuple

from hip_reflex.control.cold_start import ColdStart
from hip_reflex.control.command import Command, Mode
from hip_reflex.control.commander_config import CommanderConfig
from hip_reflex.control.efforts import command_efforts, NO_FEEDBACK
from hip_reflex.control.followers import FOLLOWERS, push_label
from hip_reflex.control.lqr import saturated_law
from hip_reflex.control.model_gate import ModelGate
from hip_reflex.control.orbit_tail import OrbitTail
from hip_reflex.control.payload import PayloadEstimate
from hip_reflex.control.sensor_guard import finite_state, SensorGuard
from hip_reflex.estimation.adaptation import TorqueGainIdentifier
from hip_reflex.estimation.detector import DisturbanceEvent
from hip_reflex.estimation.estimator import EstimatedState
from hip_reflex.estimation.tick_period import TickPeriod
from hip_reflex.model.lipfm import LipfmParams
from hip_reflex.model.robot_model import RobotModel

__all__ = ['Command', 'Commander', 'CommanderConfig', 'Mode']

#: Re-plans per push after a closed-loop hand-over (``|S| > reenter_s``); more
#: would cycle between plan and LQR when no plan can do better.
_MAX_REENTRIES = 2


class Commander:
    """
    Choose the one hip-torque command of each control tick.

    Parameters
    ----------
    model : RobotModel
        The robot.
    config : CommanderConfig
        Settings.
    params : LipfmParams, optional
        LIPFM parameters; default ``model.lipfm_params()``.
    identifier : TorqueGainIdentifier, optional
        A shared online identifier (it outlives this Commander, e.g. in a node
        that rebuilds the Commander when a setting changes); default: a new one
        on ``params`` if ``config.adaptation.enabled``.

    """

    def __init__(self, model: RobotModel, config: CommanderConfig,
                 params: Optional[LipfmParams] = None,
                 identifier: Optional[TorqueGainIdentifier] = None):
        if not isinstance(model, RobotModel):
            raise TypeError(f'model must be a RobotModel, got {model!r}')
        if not isinstance(config, CommanderConfig):
            raise TypeError(f'config must be a CommanderConfig, got {config!r}')
        if identifier is not None and not isinstance(identifier, TorqueGainIdentifier):
            raise TypeError(f'identifier must be a TorqueGainIdentifier, got {identifier!r}')
        self._model = model
        self._config = config
        self._kind = FOLLOWERS[config.controller]
        params = model.lipfm_params() if params is None else params
        self._tau_max = float(params.tau_max)
        self._gain = config.lqr_gain
        self._set_params(params)
        if identifier is None and config.adaptation.enabled:
            identifier = TorqueGainIdentifier(params, config.adaptation)
        self._gate = ModelGate(identifier, params, config.lqr_gain, config.lqr_weights,
                               model.com_height)
        self._cold = ColdStart(identifier)
        self._guard = SensorGuard(model, config.sensor_timeout)
        self._ticks = TickPeriod(config.control_period)  # the measured tick period
        self._payload = PayloadEstimate(config.payload)  # outlives reset()
        self.reset()
        if identifier is not None:
            self._adapt()

    def _set_params(self, params):
        """Plan, feed back and judge recoverability with ``params`` from now on."""
        self._params = params
        self._omega = float(params.omega)
        self._plan_params = LipfmParams(
            mass=params.mass, com_height=params.com_height, inertia=params.inertia,
            tau_max=self._tau_max * self._config.torque_headroom, gravity=params.gravity)

    @property
    def identifier(self) -> Optional[TorqueGainIdentifier]:
        """Return the online torque-gain estimator (None: adaptation off)."""
        return self._gate.identifier

    @property
    def gain(self) -> Tuple[float, float, float, float]:
        """Return the LQR gain in use (re-designed for the identified model if adapting)."""
        return self._gain

    @property
    def params(self) -> LipfmParams:
        """Return the LIPFM in use (the identified one if adapting)."""
        return self._params

    @property
    def model_trusted(self) -> bool:
        """Return False while the identified model is off beyond ``model_tolerance``."""
        return self._gate.trusted

    def _adapt(self):
        """
        Act on the identified model: keep the configured one, or re-design the LQR and gate.

        The model gate (:class:`hip_reflex.control.model_gate.ModelGate`)
        decides; when it closes, a running closed-loop primitive is dropped for
        the LQR and no new one is planned.
        """
        gate = self._gate
        if gate.adapt():
            self._gain = gate.gain
            # A running follower keeps the model it was started with: changing
            # its plan model mid-primitive made it fall on the nominal robot
            # (docs/robustness.md); the next push plans with the new one.
            self._set_params(gate.params)
        if not gate.trusted and self._mode is Mode.PRIMITIVE and self._follower is not None \
                and self._follower.closed_loop:
            self._drop_plan()
            self._handed_over = True
            self._reentries = _MAX_REENTRIES
            self._mode = Mode.STANDING
            self._reason = f'{gate.untrusted_reason}: primitive dropped, LQR'

    def reset(self):
        """
        Back to STANDING with no plan and no remembered state.

        The identifier and the payload estimate stay: they hold what was learnt
        of the robot, which a cancelled push or a best effort does not change.
        """
        self._mode = Mode.STANDING
        self._primitive = None
        self._start = None
        self._guard.reset()
        self._follower = None
        self._handed_over = False
        self._orbit = None  # the OrbitTail of a closed-loop hand-over
        self._reentries = 0
        self._reason = 'standing'
        self._cold.clear()

    @property
    def mode(self) -> Mode:
        """Return the mode of the last tick."""
        return self._mode

    @property
    def tick_period(self) -> float:
        """
        Return the measured tick period [s]: how long this tick's command will be held.

        The median of the recent intervals between ticks
        (:class:`hip_reflex.estimation.tick_period.TickPeriod`), ``control_period``
        until three are in: a robot or simulator that ticks at another rate
        than configured is followed by what is measured, and a single gap does
        not move it (the open-loop primitive's mean torque over a tick and the
        follower's look-ahead use it).
        """
        return self._ticks.period

    def lqr_torque(self, state) -> float:
        """Return the saturated LQR torque ``clip(-K s, +-tau_max)`` [N m] (paper Eq. 39)."""
        return saturated_law(self._gain, state.x, state.x_dot, state.theta,
                             state.theta_dot, self._tau_max)

    def _lqr_of(self, s) -> float:
        """Return the saturated LQR torque [N m] of a state 4-tuple ``s``."""
        return saturated_law(self._gain, s[0], s[1], s[2], s[3], self._tau_max)

    def _clip(self, tau):
        limit = self._tau_max
        if not math.isfinite(tau):
            return 0.0
        return -limit if tau < -limit else (limit if tau > limit else tau)

    def _start_follower(self, stamp, initial, event):
        """
        Plan with a new follower from ``initial`` (a LipfmState) at ``stamp``.

        ``initial`` is about the corrected CoM (as the detector's events are);
        the plan gets what the payload's hold leaves, ``headroom (tau_max - |tau_h|)``.
        """
        params, plan, hold = self._params, self._plan_params, abs(self._payload.hold)
        if hold > 0.0:
            left = 1.0 - hold / self._tau_max
            params = replace(params, tau_max=params.tau_max * left)
            plan = replace(plan, tau_max=plan.tau_max * left)
        follower = self._kind.make(params, plan, self._gain, self._config, self._lqr_of)
        self._orbit = None
        primitive, reason = follower.begin(stamp, initial, event)
        if primitive is None:
            self._enter_unrecoverable(reason)
            return
        self._follower = follower
        self._handed_over = False
        self._mode = Mode.PRIMITIVE
        self._primitive = primitive
        self._start = stamp
        self._reason = reason

    def _plan(self, event: DisturbanceEvent):
        """Plan from an event: PRIMITIVE or UNRECOVERABLE."""
        kind = self._kind
        self._reentries = 0
        if kind.make is None:
            self._reason = f'{push_label(event)}: LQR only'
            return
        closed = kind.closed_loop  # the paper's baselines plan as in the paper
        if closed and not self._gate.trusted:
            self._reason = f'{push_label(event)}: {self._gate.untrusted_reason}: LQR only'
            return
        if closed and self._cold.defer(event):
            self._mode = Mode.STANDING
            self._drop_plan()
            self._reason = (f'{push_label(event)}: cold start, '
                            'LQR while the torque gains are identified')
            return
        self._cold.clear()
        self._follower = None
        self._handed_over = False
        self._orbit = None
        if not event.recoverable:
            self._enter_unrecoverable(
                f'unrecoverable push: |S0| = {abs(event.s0):.4g} m/s >= Phi = '
                f'{self._params.phi:.4g} m/s (case {event.case}); step required')
            return
        self._start_follower(event.stamp, event.initial, event)

    def _drop_plan(self):
        """Forget the running plan: primitive, its start, follower and orbit tail."""
        self._primitive = None
        self._start = None
        self._follower = None
        self._orbit = None

    def _enter_unrecoverable(self, reason):
        self._mode = Mode.UNRECOVERABLE
        self._primitive = None
        self._start = None
        self._follower = None
        self._reason = reason

    def tick(self, now: float, state: Optional[EstimatedState],
             event: Optional[DisturbanceEvent] = None) -> Command:
        """
        Return the one command of this tick, then feed the online identifier.

        Parameters
        ----------
        now : float
            Current time [s] (same clock as the sample stamps).
        state : EstimatedState or None
            The latest estimate (None if there is none yet).
        event : DisturbanceEvent, optional
            A push detected since the last tick.

        Raises
        ------
        ValueError
            If ``now`` is not finite.

        """
        cmd = self._tick(now, state, event)
        gate = self._gate
        if gate.identifier is None:
            return cmd
        # The LIPFM of the gains: fresh data, near the standing height (not settling at
        # start-up, not on the ground), not the best effort of a robot beyond capture.
        fed = (cmd.mode not in (Mode.STALE, Mode.UNRECOVERABLE) and state is not None
               and finite_state(state) and self._payload.settled(now))
        if fed:  # the flywheel's torque, about the corrected CoM: a payload is no torque gain
            payload = self._payload
            fitted = gate.observe(state, cmd.tau - payload.hold_at(state.theta),
                                  payload.corrected(state))
        else:
            fitted = gate.observe(None, cmd.tau, None)
        if fitted:
            self._adapt()
        return cmd

    def _tick(self, now: float, state: Optional[EstimatedState],
              event: Optional[DisturbanceEvent] = None) -> Command:
        """Return the one command of this tick (:meth:`tick` without the identifier)."""
        if not math.isfinite(now):
            raise ValueError(f'Commander.tick: now must be finite, got {now!r}')
        cfg = self._config
        self._ticks.tick(now)
        stale = self._guard.stale_reason(now, state)
        if stale is not None:
            self._mode = Mode.STALE
            self._drop_plan()
            self._cold.clear()
            self._handed_over = False
            self._reason = stale
            self._payload.commanded(None)
            hold = self._guard.hold_state
            return Command(now, Mode.STALE, 0.0,
                           command_efforts(self._model, 0.0, hold, NO_FEEDBACK), self._reason)
        if self._mode is Mode.STALE:
            self._mode = Mode.STANDING
            self._reason = 'sensors back: LQR'
        payload = self._payload
        payload.observe(now, state, self._params)  # with the last tick's command

        if event is not None:
            self._cold.clear()
            if self._gate.identifier is not None:
                self._gate.pause(event.stamp)  # the push's force is no torque gain
            self._payload.rewind(event.stamp)  # nor a payload
            self._plan(event)
        elif self._cold.pending:
            ready = self._cold.ready(now, state, self._payload.lipfm_state(state), self._omega,
                                     self._params.phi)
            if ready is not None:
                self._plan(ready)

        if (self._handed_over and self._mode is Mode.STANDING and event is None
                and self._reentries < _MAX_REENTRIES
                and abs(payload.stable_offset(state, self._omega)) > cfg.closed_loop.reenter_s):
            self._reentries += 1
            # Hysteresis of the closed-loop hand-over: far off the orbit again.
            self._start_follower(now, payload.lipfm_state(state), None)

        tau = None
        if self._mode is Mode.PRIMITIVE:
            follower = self._follower
            tau = follower.torque(now, payload.corrected(state), self._ticks.period)
            self._primitive, self._start = follower.primitive, follower.start_stamp
            self._reason = follower.reason
            if tau is None:  # handed over to the LQR
                self._mode = Mode.STANDING
                self._follower = None
                if follower.closed_loop and not follower.lqr_faster:
                    self._handed_over = True
                    if cfg.closed_loop.orbit_tail:
                        self._orbit = OrbitTail(now, self._payload.corrected(state))
                self._primitive = None
                self._start = None
            else:
                tau = self._clip(tau + payload.hold_at(state.theta))
        elif self._mode is Mode.UNRECOVERABLE:
            s = payload.stable_offset(state, self._omega)
            if abs(s) < cfg.unrecoverable_exit_s:
                self._mode = Mode.STANDING
                self._reason = f'|S| = {abs(s):.3g} m/s captured: LQR'
            else:
                tau = math.copysign(self._tau_max, s)
                payload.commanded(None)  # the best effort: no observation of it
                return Command(now, Mode.UNRECOVERABLE, tau,
                               self._efforts(tau, state), self._reason, step_required=True)
        if tau is None:
            if self._mode is not Mode.STANDING:  # defensive: cannot happen
                self._mode = Mode.STANDING
            tau = self._standing_torque(now, state)
            return Command(now, Mode.STANDING, tau, self._efforts(tau, state), self._reason)
        payload.commanded(tau)
        return Command(now, Mode.PRIMITIVE, tau, self._efforts(tau, state), self._reason,
                       primitive=self._primitive, primitive_start=self._start)

    def com_offset_for(self, state: Optional[EstimatedState]) -> float:
        """Return the payload's ``b`` [m] for the detector (a first sample starts it)."""
        payload = self._payload
        payload.start(state)
        return payload.offset

    @property
    def payload(self) -> Tuple[float, float]:
        """Return the payload estimate: the CoM offset ``b`` [m], the hold ``tau_h`` [N m]."""
        return self._payload.offset, self._payload.hold

    def _standing_torque(self, now, state) -> float:
        """
        Return the LQR torque [N m]: on the orbit tail after a hand-over, else plain.

        Both on the state corrected by the payload estimate, with its holding
        torque fed forward.
        """
        payload = self._payload
        corrected = payload.corrected(state)
        hold = payload.hold_at(state.theta)
        tau = None
        if self._orbit is not None:
            tau = self._orbit.torque(now, corrected, self._gain, self._omega, self._tau_max,
                                     hold)
            if tau is None:
                self._orbit = None
        if tau is None:
            tau = saturated_law(self._gain, corrected.x, corrected.x_dot, state.theta,
                                state.theta_dot, self._tau_max, hold)
        payload.commanded(tau)
        return tau

    def _efforts(self, tau, state):
        return command_efforts(self._model, tau, state, self._config.height_gains)
