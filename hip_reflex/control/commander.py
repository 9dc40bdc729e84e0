"""
The single commander (issue 5 items 3-5, 7, 8) as a pure state machine.

:class:`Commander` is ticked at the control rate with the current time, the
latest estimate and (when the detector fired) a :class:`DisturbanceEvent`.
Every tick returns exactly one :class:`Command`: one total hip torque ``tau``
[N m] on the trunk, the four joint efforts (hips ``-tau/2`` each, knees from
the virtual-leg height hold, :mod:`hip_reflex.model.virtual_leg`), the mode and a
human-readable reason.  Modes:

``STANDING``
    Saturated LQR, ``tau = clip(-K s, +-tau_max)`` with ``s = (x, x_dot,
    theta, theta_dot)`` and ``K`` from :func:`hip_reflex.control.lqr.design_lqr`.
``PRIMITIVE``
    A push was detected.  With ``controller='closed_loop'`` (default; also
    ``'tracking'``, ``'replan'``) a closed-loop follower of
    :mod:`hip_reflex.control.replanner` commands each tick (tracking or re-planning,
    residual stages, pitch guard) until its state-based hand-over; the LQR
    then acts on the deviation from the stable orbit (the orbit tail), and a
    new push or ``|S| > reenter_s`` re-plans.  With ``'open_loop'`` (the
    paper) or ``'pratt'``: a primitive planned from the event's frozen state
    (:func:`hip_reflex.planning.solver.solve_primitive`); it is followed from the
    event's stamp.  Each tick commands the *average* primitive torque over
    the tick ``[t, t + dt)``, so the commanded impulse matches the plan
    whatever the tick phase; in the tick where the primitive ends (``t <= T <
    t + dt``) the rest of the tick gets the LQR torque, and from the next tick
    on the mode is ``STANDING``: the hand-over happens within one tick.  An
    event during a primitive re-plans from the event's (current) state.
``UNRECOVERABLE``
    ``|S0| >= Phi`` or no admissible primitive: best effort, the saturated
    single bang towards capture ``tau = sgn(S) tau_max`` from the current
    ``S``, with ``step_required = True``.  Left for ``STANDING`` once ``|S|``
    falls below ``unrecoverable_exit_s``; a new event re-plans.
``STALE``
    No estimate yet, or its older input is more than ``sensor_timeout`` old.
    Safe command: **zero hip torque, and the knees' gravity feed-forward
    (``F_z = M g``, no feedback) computed on the last good state** (on the
    nominal standing pose if there never was one).  Why: without fresh data
    no feedback is trustworthy, and a hip torque computed from old data can
    inject energy in the wrong direction; zero hip torque cannot.  The knees
    are not zeroed because the robot would fold onto its knees at once (the
    standing knee torque is about 16 N m each), while the unforced LIPFM
    diverges only with ``e^{omega t}`` (``1/omega`` = 0.2 s), so a short
    dropout is survivable and the LQR resumes from the fresh state (any
    primitive in progress is dropped: its timing is meaningless by then).

The output is always finite, ``|tau| <= tau_max`` and every effort within its
joint limit.
"""

from dataclasses import dataclass, replace
import enum
import math
from typing import Optional, Sequence, Tuple

from hip_reflex.control.control_defaults import lqr_gain as design_gain
from hip_reflex.control.lqr import saturated_law
from hip_reflex.control.replanner import (ClosedLoopConfig, CONTROLLERS, orbit_reference,
                                          ReplanningFollower, TrackingFollower)
from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.estimation.adaptation import AdaptationConfig, TorqueGainIdentifier
from hip_reflex.estimation.detector import DisturbanceEvent
from hip_reflex.estimation.estimator import EstimatedState
from hip_reflex.estimation.tick_period import TickPeriod
from hip_reflex.model.leg_kinematics import com_position, standing_pose
from hip_reflex.model.lipfm import LipfmParams
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.model.virtual_leg import DEFAULT_HEIGHT_GAINS, HeightGains, joint_efforts
from hip_reflex.planning.solver import solve_primitive
import numpy as np

_NO_FEEDBACK = HeightGains(0.0, 0.0)

#: Re-plans per push after a closed-loop hand-over (``|S| > reenter_s``); more
#: would cycle between plan and LQR when no plan can do better.
_MAX_REENTRIES = 2

#: Controllers with a closed-loop follower; only they wait for the identification
#: at a cold start and yield to the LQR when the model is off (the open-loop and
#: Pratt baselines play their primitive as in the paper).
_FOLLOWERS = ('closed_loop', 'tracking', 'replan')


class Mode(str, enum.Enum):
    """Who commands the hip torque in a tick."""

    STANDING = 'STANDING'
    PRIMITIVE = 'PRIMITIVE'
    UNRECOVERABLE = 'UNRECOVERABLE'
    STALE = 'STALE'


@dataclass(frozen=True)
class CommanderConfig:
    """
    Settings of :class:`Commander`.

    Attributes
    ----------
    lqr_gain : sequence of 4 float or (1, 4) array
        ``K`` of ``tau = -K (x, x_dot, theta, theta_dot)`` [N, N s, N m, N m s]
        (e.g. from :func:`hip_reflex.control.lqr.design_lqr`).
    control_period : float
        Nominal tick period [s], > 0: the starting value of the measured
        period (:attr:`Commander.tick_period`) with which a tick's torque is
        averaged over the time it will be held.
    sensor_timeout : float
        Age of the older input stream beyond which the mode is STALE [s], > 0.
    torque_headroom : float
        Fraction (0, 1] of ``tau_max`` the primitive is planned with (the rest
        is headroom); the command is clipped to the full ``tau_max``.
    theta_max : float or None
        Trunk pitch limit for the planner [rad] (None: not checked).
    mu : float or None
        Friction coefficient for the planner (None: not checked).
    unrecoverable_exit_s : float
        ``|S|`` [m/s] below which UNRECOVERABLE hands over to STANDING.
    height_gains : HeightGains
        Knee height-hold gains.
    controller : str
        Who follows a push (:data:`hip_reflex.control.replanner.CONTROLLERS`):
        ``'closed_loop'`` (default) re-plans the primitive from the measured
        state (:class:`hip_reflex.control.replanner.ReplanningFollower`);
        ``'tracking'`` tracks the nominal primitive with LQR feedback
        (:class:`hip_reflex.control.replanner.TrackingFollower`); ``'open_loop'`` plays
        the primitive planned at the push (the paper); ``'pratt'`` plays
        Pratt's single bang (Eq. 9) open loop; ``'lqr'`` ignores pushes (the
        saturated LQR alone, the baseline).
    closed_loop : ClosedLoopConfig
        Settings of the closed-loop followers.
    adaptation : AdaptationConfig
        Online identification of the torque gains (:mod:`hip_reflex.estimation.adaptation`);
        off by default here (the nodes and :mod:`hip_reflex.eval.evaluation` turn it on).
    lqr_weights : tuple (q, r) or None
        LQR weights (:func:`hip_reflex.control.control_defaults.lqr_gain`) with which
        ``lqr_gain`` is re-designed for an identified model that is off beyond
        the tolerance; None: the gain is kept (the gate still acts).

    """

    lqr_gain: Sequence[float]
    control_period: float = 0.001  # [s]
    sensor_timeout: float = 0.05  # [s]
    torque_headroom: float = 1.0  # [-]
    theta_max: Optional[float] = None  # [rad]
    mu: Optional[float] = None  # [-]
    unrecoverable_exit_s: float = 0.01  # [m/s]
    height_gains: HeightGains = DEFAULT_HEIGHT_GAINS
    controller: str = 'closed_loop'
    closed_loop: ClosedLoopConfig = ClosedLoopConfig()
    adaptation: AdaptationConfig = AdaptationConfig(enabled=False)
    lqr_weights: Optional[Tuple[Sequence[float], float]] = None

    def __post_init__(self):
        if self.controller not in CONTROLLERS:
            raise ValueError(f'CommanderConfig.controller must be one of {CONTROLLERS}, '
                             f'got {self.controller!r}')
        if not isinstance(self.closed_loop, ClosedLoopConfig):
            raise ValueError(f'CommanderConfig.closed_loop must be a ClosedLoopConfig, '
                             f'got {self.closed_loop!r}')
        try:  # accepts a 4-sequence or a (1, 4) gain matrix
            gain = tuple(float(k) for k in np.asarray(self.lqr_gain, dtype=float).ravel())
        except (TypeError, ValueError):
            raise ValueError(f'CommanderConfig.lqr_gain must be 4 numbers, '
                             f'got {self.lqr_gain!r}') from None
        if len(gain) != 4 or not all(math.isfinite(k) for k in gain):
            raise ValueError(f'CommanderConfig.lqr_gain must be 4 finite numbers, got {gain!r}')
        object.__setattr__(self, 'lqr_gain', gain)
        for name in ('control_period', 'sensor_timeout', 'torque_headroom',
                     'unrecoverable_exit_s'):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value) or value <= 0.0):
                raise ValueError(f'CommanderConfig.{name} must be finite and > 0, got {value!r}')
        if self.torque_headroom > 1.0:
            raise ValueError(f'CommanderConfig.torque_headroom must be <= 1, '
                             f'got {self.torque_headroom!r}')
        for name in ('theta_max', 'mu'):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, (int, float))
                                      or not math.isfinite(value) or value <= 0.0):
                raise ValueError(f'CommanderConfig.{name} must be None or finite > 0, '
                                 f'got {value!r}')
        if not isinstance(self.adaptation, AdaptationConfig):
            raise ValueError(f'CommanderConfig.adaptation must be an AdaptationConfig, '
                             f'got {self.adaptation!r}')
        if self.lqr_weights is not None:
            try:
                q, r = self.lqr_weights
                design_gain(RobotModel().lipfm_params(), q, r)
            except (TypeError, ValueError) as exc:
                raise ValueError(f'CommanderConfig.lqr_weights must be (q, r) of an LQR '
                                 f'design, got {self.lqr_weights!r}: {exc}') from None
        if not isinstance(self.height_gains, HeightGains):
            raise ValueError(f'CommanderConfig.height_gains must be HeightGains, '
                             f'got {self.height_gains!r}')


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


def primitive_average(primitive, t0: float, t1: float) -> float:
    """
    Return the mean torque [N m] of a primitive over ``[t0, t1]`` (zero outside ``[0, T)``).

    Exact for the piecewise-constant profile ``(sign, -sign, sign) tau_max`` on
    ``[0, aT), [aT, bT), [bT, T)``.
    """
    if not t1 > t0:
        return float(primitive.torque(t0))
    t_a, t_b, t_end = primitive.switch_times()
    tau = primitive.sign * primitive.tau_max
    total = 0.0
    for start, end, value in ((0.0, t_a, tau), (t_a, t_b, -tau), (t_b, t_end, tau)):
        lo = start if start > t0 else t0
        hi = end if end < t1 else t1
        if hi > lo:
            total += value * (hi - lo)
    return total / (t1 - t0)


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
        params = model.lipfm_params() if params is None else params
        self._tau_max = float(params.tau_max)
        self._gain = config.lqr_gain
        self._configured = params
        self._set_params(params)
        if identifier is None and config.adaptation.enabled:
            identifier = TorqueGainIdentifier(params, config.adaptation)
        self._identifier = identifier
        self._used_ratios = (1.0, 1.0, 1.0)
        self._model_trusted = True
        self._untrusted_reason = ''
        q_hip, q_knee = standing_pose(model)
        x, z_foot = com_position(model, 0.0, q_hip, q_knee)
        self._nominal = EstimatedState(stamp=0.0, x=x, x_dot=0.0, theta=0.0, theta_dot=0.0,
                                       z=z_foot + model.foot_radius, z_dot=0.0,
                                       q_hip=q_hip, q_knee=q_knee)
        self._ticks = TickPeriod(config.control_period)  # the measured tick period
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
        return self._identifier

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
        return self._model_trusted

    def _adapt(self):
        """
        Act on the identified model: keep the configured one, or re-design the LQR and gate.

        While the identified ``a`` and ``c`` are within ``model_tolerance`` of
        the configured model, that model and the configured gain are used (the
        estimate scatters by a few per cent on the nominal robot; following it
        only detuned the LQR: docs/robustness.md).  Beyond it the LQR is
        re-designed for the identified model (applied in steps of
        ``min_change``), a running primitive is dropped for the LQR and no new
        one is planned (the time-optimal bangs amplify a model error; the
        re-designed LQR does not need the model to be exact).
        """
        ident = self._identifier
        cfg = ident.config
        ratios = ident.ratios
        departure = ident.departure
        trusted = ident.significant_departure <= cfg.model_tolerance
        target = (1.0, 1.0, 1.0) if trusted else ratios
        if max(abs(a / b - 1.0) for a, b in zip(target, self._used_ratios)) > cfg.min_change \
                or (trusted and self._used_ratios != target):
            self._used_ratios = target
            if trusted:
                params, self._gain = self._configured, self._config.lqr_gain
            else:
                params = ident.params()
                if self._config.lqr_weights is not None:
                    q, r = self._config.lqr_weights
                    try:
                        self._gain = design_gain(params, q, r)
                    except ValueError:  # no stabilising design (cannot happen in the bounds)
                        pass
            # A running follower keeps the model it was started with: changing
            # its plan model mid-primitive made it fall on the nominal robot
            # (docs/robustness.md); the next push plans with the new one.
            self._set_params(params)
        if not trusted and self._model_trusted:
            sigma_a, sigma_c = ident.standard_errors
            self._untrusted_reason = (
                f'identified model off by {departure:.1%} (a x{ratios[0]:.3f} +- {sigma_a:.3f}, '
                f'c x{ratios[1]:.3f} +- {sigma_c:.3f}) > model_tolerance '
                f'{cfg.model_tolerance:.1%}')
        self._model_trusted = trusted
        if not trusted and self._mode is Mode.PRIMITIVE and self._follower is not None:
            self._drop_plan()
            self._handed_over = True
            self._reentries = _MAX_REENTRIES
            self._mode = Mode.STANDING
            self._reason = f'{self._untrusted_reason}: primitive dropped, LQR'

    def reset(self):
        """Back to STANDING with no plan and no remembered state (the identifier stays)."""
        self._mode = Mode.STANDING
        self._primitive = None
        self._start = None
        self._last_good = None
        self._follower = None
        self._handed_over = False
        self._orbit = None  # (stamp, state) of a closed-loop hand-over: the orbit tail
        self._reentries = 0
        self._reason = 'standing'
        self._deferred = None  # (event, identifier samples then): cold-start wait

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

    def _orbit_tail(self, now, state):
        """
        Tail LQR after a closed-loop hand-over, on the deviation from the stable orbit.

        ``tau = clip(-K (s - s_ref(t)))`` with ``s_ref`` the stable-orbit part of
        the state at the hand-over decaying like ``e^{-omega t}``
        (:func:`hip_reflex.control.replanner.orbit_reference`): the LQR then corrects
        only what is off the orbit instead of pulling the CoM back itself
        (which costs a trunk excursion that it restores only slowly).
        """
        stamp, handed = self._orbit
        elapsed = now - stamp
        if elapsed * self._omega > 30.0:
            self._orbit = None
            return self.lqr_torque(state)
        ref = orbit_reference(handed, self._omega, max(elapsed, 0.0))
        return saturated_law(self._gain, state.x - ref[0], state.x_dot - ref[1],
                             state.theta, state.theta_dot, self._tau_max)

    def _clip(self, tau):
        limit = self._tau_max
        if not math.isfinite(tau):
            return 0.0
        return -limit if tau < -limit else (limit if tau > limit else tau)

    def _new_follower(self):
        cfg = self._config
        cls = ReplanningFollower if cfg.controller == 'replan' else TrackingFollower
        return cls(self._params, self._plan_params, self._gain, cfg.closed_loop,
                   theta_max=cfg.theta_max, mu=cfg.mu)

    def _start_follower(self, stamp, initial, what):
        """Closed-loop plan from ``initial`` (a LipfmState) at ``stamp``."""
        follower = self._new_follower()
        self._orbit = None
        try:
            primitive = follower.start(stamp, initial.as_tuple())
        except ValueError as exc:  # UnrecoverableDisturbance or malformed input
            self._enter_unrecoverable(f'no admissible primitive: {exc}; step required')
            return
        self._follower = follower
        self._handed_over = False
        self._mode = Mode.PRIMITIVE
        self._primitive = primitive
        self._start = stamp
        self._reason = f'{what}: {follower.reason}'

    def _plan(self, event: DisturbanceEvent):
        """Plan from an event: PRIMITIVE or UNRECOVERABLE."""
        controller = self._config.controller
        self._reentries = 0
        if controller == 'lqr':
            self._reason = f'push (case {event.case}, S0 = {event.s0:.4g} m/s): LQR only'
            return
        closed = controller in _FOLLOWERS  # the paper's baselines plan as in the paper
        if closed and not self._model_trusted:
            self._reason = (f'push (case {event.case}, S0 = {event.s0:.4g} m/s): '
                            f'{self._untrusted_reason}: LQR only')
            return
        ident = self._identifier
        if (closed and self._deferred is None and ident is not None
                and ident.samples < ident.config.cold_samples):
            self._deferred = (event, ident.samples)
            self._mode = Mode.STANDING
            self._drop_plan()
            self._reason = (f'push (case {event.case}, S0 = {event.s0:.4g} m/s): cold start, '
                            'LQR while the torque gains are identified')
            return
        self._deferred = None
        self._follower = None
        self._handed_over = False
        self._orbit = None
        if not event.recoverable:
            self._enter_unrecoverable(
                f'unrecoverable push: |S0| = {abs(event.s0):.4g} m/s >= Phi = '
                f'{self._params.phi:.4g} m/s (case {event.case}); step required')
            return
        if closed:
            self._start_follower(event.stamp, event.initial,
                                 f'push (case {event.case}, S0 = {event.s0:.4g} m/s)')
            return
        kind = 'PRATT' if controller == 'pratt' else 'auto'
        try:
            primitive = solve_primitive(event.initial, self._plan_params, kind,
                                        theta_max=self._config.theta_max, mu=self._config.mu)
        except UnrecoverableDisturbance as exc:
            self._enter_unrecoverable(f'no admissible primitive ({exc.reason}): {exc}; '
                                      'step required')
            return
        except ValueError as exc:  # malformed plan inputs: never leave the robot uncommanded
            self._enter_unrecoverable(f'planning failed: {exc}; step required')
            return
        self._mode = Mode.PRIMITIVE
        self._primitive = primitive
        self._start = event.stamp
        self._reason = (f'{primitive.kind} primitive (case {event.case}, S0 = {event.s0:.4g} '
                        f'm/s, T = {primitive.T:.4g} s, a = {primitive.a:.4g}, '
                        f'b = {primitive.b:.4g})')

    def _deferred_event(self, now, state):
        """
        Return the deferred push re-stated at ``now``, or None to keep waiting.

        Ready once the identifier has ``cold_samples`` windows more than at the
        push or ``cold_wait`` has passed; the plan starts from the current state
        (``S``, recoverability re-evaluated on the model in use).
        """
        event, samples = self._deferred
        cfg = self._identifier.config
        if (self._identifier.samples < samples + cfg.cold_samples
                and now - event.stamp < cfg.cold_wait):
            return None
        initial = state.lipfm_state()
        s0 = self._omega * initial.x + initial.x_dot
        phi = self._params.phi
        return replace(event, stamp=state.stamp, state=state, initial=initial, s0=s0,
                       recoverable=abs(s0) < phi, margin=1.0 - abs(s0) / phi)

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

    def _efforts(self, tau, state, gains):
        try:
            return joint_efforts(self._model, tau, state.theta, state.q_hip, state.q_knee,
                                 state.x, state.z, state.z_dot, gains=gains)
        except ValueError:
            # CoM at or below the ground (fallen): no meaningful height hold.
            hip = -tau / self._model.leg_count
            return hip, 0.0, hip, 0.0

    @staticmethod
    def _finite(state):
        # One isfinite of the sum (a NaN or an infinity anywhere makes it non-finite;
        # only values near 1e308 could overflow it, and those are no state either):
        # the per-value generator cost 5 us a tick.
        return math.isfinite(
            state.stamp + state.x + state.x_dot + state.theta + state.theta_dot + state.z
            + state.z_dot + state.q_hip + state.q_knee + state.joint_stamp + state.imu_stamp)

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
        ident = self._identifier
        if ident is None:
            return cmd
        # The LIPFM of the gains: fresh data, near the standing height (not settling at
        # start-up, not on the ground), not the best effort of a robot beyond capture.
        if (cmd.mode not in (Mode.STALE, Mode.UNRECOVERABLE) and state is not None
                and self._finite(state)
                and abs(state.z - self._model.com_height) <= ident.config.height_band):
            if ident.update(state.stamp, (state.x, state.x_dot, state.theta, state.theta_dot),
                            cmd.tau):
                self._adapt()
        else:
            ident.interrupt()  # no window may span a tick that was not fed
        return cmd

    def _tick(self, now: float, state: Optional[EstimatedState],
              event: Optional[DisturbanceEvent] = None) -> Command:
        """Return the one command of this tick (:meth:`tick` without the identifier)."""
        if not math.isfinite(now):
            raise ValueError(f'Commander.tick: now must be finite, got {now!r}')
        cfg = self._config
        self._ticks.tick(now)
        if state is not None and not self._finite(state):
            state = None
        if state is not None:
            self._last_good = state
        age = None if state is None else now - state.oldest_stamp
        if age is None or age > cfg.sensor_timeout:
            self._mode = Mode.STALE
            self._drop_plan()
            self._deferred = None
            self._handed_over = False
            if age is None:
                self._reason = 'no sensor data'
            else:
                self._reason = (f'sensors stale: joint age {now - state.joint_stamp:.3g} s, '
                                f'IMU age {now - state.imu_stamp:.3g} s > '
                                f'{cfg.sensor_timeout:.3g} s; zero hip torque, knee gravity hold')
            hold = self._last_good if self._last_good is not None else self._nominal
            return Command(now, Mode.STALE, 0.0, self._efforts(0.0, hold, _NO_FEEDBACK),
                           self._reason)
        if self._mode is Mode.STALE:
            self._mode = Mode.STANDING
            self._reason = 'sensors back: LQR'

        if event is not None:
            self._deferred = None
            if self._identifier is not None:
                self._identifier.pause(event.stamp)  # the push's force is no torque gain
            self._plan(event)
        elif self._deferred is not None:
            ready = self._deferred_event(now, state)
            if ready is not None:
                self._plan(ready)

        if (self._handed_over and self._mode is Mode.STANDING and event is None
                and self._reentries < _MAX_REENTRIES
                and abs(self._omega * state.x + state.x_dot) > cfg.closed_loop.reenter_s):
            self._reentries += 1
            # Hysteresis of the closed-loop hand-over: far off the orbit again.
            self._start_follower(now, state.lipfm_state(), 'left the LQR region, re-plan')

        tau = None
        if self._mode is Mode.PRIMITIVE and self._follower is not None:
            follower = self._follower
            tau = follower.torque(now, (state.x, state.x_dot, state.theta, state.theta_dot),
                                  self._ticks.period)
            self._primitive, self._start = follower.primitive, follower.start_stamp
            self._reason = follower.reason
            if tau is None:
                self._mode = Mode.STANDING
                self._follower = None
                self._handed_over = True
                if cfg.closed_loop.orbit_tail:
                    self._orbit = (now, (state.x, state.x_dot, state.theta, state.theta_dot))
                self._primitive = None
                self._start = None
            else:
                tau = self._clip(tau)
        primitive, start = self._primitive, self._start
        if self._mode is Mode.PRIMITIVE and self._follower is None:
            t0 = now - start
            if t0 < 0.0:
                t0 = 0.0
            dt = self._ticks.period
            t_end = primitive.T
            if t0 >= t_end:
                self._mode = Mode.STANDING
                self._primitive = None
                self._start = None
                self._reason = f'{primitive.kind} primitive ended: LQR'
            elif t0 + dt <= t_end:
                tau = self._clip(primitive_average(primitive, t0, t0 + dt))
            else:  # ends inside this tick: the rest of the tick is the LQR's
                part = (t_end - t0) / dt
                tau = self._clip(part * primitive_average(primitive, t0, t_end)
                                 + (1.0 - part) * self.lqr_torque(state))
        elif self._mode is Mode.UNRECOVERABLE:
            s = self._omega * state.x + state.x_dot
            if abs(s) < cfg.unrecoverable_exit_s:
                self._mode = Mode.STANDING
                self._reason = f'|S| = {abs(s):.3g} m/s captured: LQR'
            else:
                tau = math.copysign(self._tau_max, s)
                return Command(now, Mode.UNRECOVERABLE, tau,
                               self._efforts(tau, state, cfg.height_gains), self._reason,
                               step_required=True)
        if tau is None:
            if self._mode is not Mode.STANDING:  # defensive: cannot happen
                self._mode = Mode.STANDING
            tau = self.lqr_torque(state) if self._orbit is None else self._orbit_tail(now, state)
            return Command(now, Mode.STANDING, tau, self._efforts(tau, state, cfg.height_gains),
                           self._reason)
        return Command(now, Mode.PRIMITIVE, tau, self._efforts(tau, state, cfg.height_gains),
                       self._reason, primitive=primitive, primitive_start=start)
