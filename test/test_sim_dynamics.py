"""
Dynamics of the simulated biped against the LIPFM (paper Eqs. 3-4).

* zero hip torque after a small impulse: the robot falls (unstable stance);
* a test-local LQR on (x, x_dot, theta, theta_dot) keeps it up;
* ideal actuators + knee height hold (hip_reflex.model.virtual_leg) + an STB
  bang-bang-bang hip torque: the simulated state follows the LIPFM closed form
  within the tolerances below, and the mismatch shrinks with the leg mass.

The knee height hold is H4's ``hip_reflex.model.virtual_leg.joint_efforts``; the hip
torque is H1's ``hip_reflex.planning.solver.solve_primitive`` (STB, UTB). The reference
trajectory is a test-local closed form (cosh/sinh), and the STB
duration is cross-checked against a local bracketed root of S(T) = 0.
"""

import math

from hip_reflex.model.lipfm import LipfmParams
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.model.virtual_leg import joint_efforts
from hip_reflex.planning.solver import solve_primitive
import numpy as np
import pytest
from scipy.linalg import solve_continuous_are
from scipy.optimize import brentq
from sim_bridge.config import SimConfig
from sim_bridge.plant import BipedPlant

pytestmark = pytest.mark.sim


def robot_model(cfg: SimConfig) -> RobotModel:
    """Return the reflex's robot model of the simulated robot."""
    return RobotModel(trunk_mass=cfg.trunk_mass, trunk_inertia=cfg.trunk_pitch_inertia,
                      thigh_length=cfg.thigh_length, shank_length=cfg.shank_length,
                      thigh_mass=cfg.thigh_mass, shank_mass=cfg.shank_mass,
                      foot_radius=cfg.foot_radius, com_height=cfg.com_height,
                      hip_torque_limit=cfg.hip_torque_limit_total,
                      knee_torque_limit=cfg.knee_actuator.torque_limit,
                      gravity=cfg.gravity, joint_names=cfg.joint_names)


def lipfm_state(obs) -> np.ndarray:
    """Return (x, x_dot, theta, theta_dot) from ground truth."""
    tr = obs.truth
    return np.array([tr.com_position_world[0] - tr.foot_position_world[0],
                     tr.com_velocity_world[0], tr.trunk_pitch, tr.trunk_pitch_rate])


def efforts(model, obs, tau):
    """Return joint efforts: hips -tau/2, knees holding the CoM height (virtual leg)."""
    q = obs.joints.position
    tr = obs.truth
    x = tr.com_position_world[0] - tr.foot_position_world[0]
    return joint_efforts(model, tau, tr.trunk_pitch, 0.5 * (q[0] + q[2]),
                         0.5 * (q[1] + q[3]), x, tr.com_position_world[2],
                         tr.com_velocity_world[2])


class Lipfm:
    """Closed-form LIPFM with piecewise-constant torque (test-local)."""

    def __init__(self, cfg: SimConfig):
        self.m = cfg.total_mass
        self.z0 = cfg.com_height
        self.j = cfg.trunk_pitch_inertia
        self.w = math.sqrt(cfg.gravity / cfg.com_height)
        self.tau_max = cfg.hip_torque_limit_total

    def advance(self, s, tau, t):
        """Return the state after ``t`` seconds of constant torque ``tau``."""
        x, xd, th, thd = s
        w = self.w
        xe = tau / (self.m * self.z0 * w * w)
        c, sh = math.cosh(w * t), math.sinh(w * t)
        return np.array([xe + (x - xe) * c + xd / w * sh, (x - xe) * w * sh + xd * c,
                         th + thd * t + 0.5 * tau / self.j * t * t, thd + tau / self.j * t])

    def bang3(self, s0, T, t, sign, a=0.25, b=0.75):
        """Return (state at t, torque at t) for a bang-bang-bang primitive (a, b, T)."""
        segs = ((0.0, a * T, sign), (a * T, b * T, -sign), (b * T, T, sign))
        s = np.asarray(s0, dtype=float)
        for t0, t1, sg in segs:
            tau = sg * self.tau_max
            if t < t1:
                return self.advance(s, tau, t - t0), tau
            s = self.advance(s, tau, t1 - t0)
        return self.advance(s, 0.0, t - T), 0.0

    def stb_duration(self, s0) -> float:
        """Return the smallest T with S(T) = 0 (bracketed on a grid, then brentq)."""
        sign = 1.0 if self.w * s0[0] + s0[1] > 0 else -1.0

        def s_end(T):
            s = self.bang3(s0, T, T, sign)[0]
            return self.w * s[0] + s[1]

        grid = np.linspace(0.01, 3.0, 300)
        vals = [s_end(T) for T in grid]
        for i in range(len(grid) - 1):
            if vals[i] * vals[i + 1] < 0.0:
                return brentq(s_end, grid[i], grid[i + 1], xtol=1e-12)
        raise AssertionError('no STB duration found')


def lipfm_params(cfg: SimConfig) -> LipfmParams:
    """Return H1's LIPFM parameters of the simulated robot (whole-robot mass)."""
    return LipfmParams(mass=cfg.total_mass, com_height=cfg.com_height,
                       inertia=cfg.trunk_pitch_inertia, tau_max=cfg.hip_torque_limit_total,
                       gravity=cfg.gravity)


def run_primitive(cfg: SimConfig, s0, kind: str = 'STB'):
    """
    Play H1's primitive open loop on the simulator from the LIPFM state ``s0``.

    Returns the max |sim - LIPFM| per state over [0, T], the max |z - z0| and
    the primitive.
    """
    lip = Lipfm(cfg)
    s0 = np.asarray(s0, dtype=float)
    prim = solve_primitive(s0, lipfm_params(cfg), kind)
    model = robot_model(cfg)
    with BipedPlant(cfg) as plant:
        obs = plant.reset(*s0)
        worst = np.zeros(4)
        z_dev = 0.0
        for _ in range(int(round(prim.T / cfg.time_step))):
            # Torque of the primitive at mid-step (the switching times fall
            # inside steps; this halves the quantisation error).
            tau = prim.torque(obs.time + 0.5 * cfg.time_step)
            obs = plant.step(efforts(model, obs, tau))
            ref = lip.bang3(s0, prim.T, obs.time, prim.sign, prim.a, prim.b)[0]
            worst = np.maximum(worst, np.abs(lipfm_state(obs) - ref))
            z_dev = max(z_dev, abs(obs.truth.com_position_world[2] - cfg.com_height))
        assert not obs.truth.fallen
    return worst, z_dev, prim


def run_stb(cfg: SimConfig, x0: float, xd0: float):
    """Return the max |sim - LIPFM| per state over the STB primitive, and T."""
    s0 = [x0, xd0, 0.0, 0.0]
    worst, z_dev, prim = run_primitive(cfg, s0, 'STB')
    assert (prim.a, prim.b) == (0.25, 0.75)
    # H1's solver and the local bracketed root agree on T.
    assert prim.T == pytest.approx(Lipfm(cfg).stb_duration(s0), abs=1e-9)
    return worst, z_dev, prim.T


def test_stb_primitive_follows_lipfm_closed_form():
    """
    Paper-sized small push (S0 = 0.22 Phi, T = 0.61 s), ideal actuators.

    Tolerances (measured mismatch, docs/simulation.md): theta 0.006 rad,
    theta_dot 0.015 rad/s (switching-time quantisation of half a step), x 0.015 m,
    x_dot 0.08 m/s (leg masses; the x error grows like e^{omega t}).
    """
    cfg = SimConfig(actuator_mode='ideal')
    worst, z_dev, T = run_stb(cfg, 0.0, 0.1)
    assert T == pytest.approx(0.605, abs=0.01)
    assert worst[2] < 0.006
    assert worst[3] < 0.015
    assert worst[0] < 0.015
    assert worst[1] < 0.08
    assert z_dev < 1e-3


def test_utb_primitive_follows_lipfm_in_pitch():
    """UTB (force and torque push) from H1's solver: theta, theta_dot follow the LIPFM."""
    cfg = SimConfig(actuator_mode='ideal')
    worst, z_dev, prim = run_primitive(cfg, [0.0, 0.05, 0.0, 0.5], 'UTB')
    assert prim.kind == 'UTB'
    # Each of the 3 torque edges (aT, bT, T) falls inside a 1 ms step; sampling
    # at mid-step leaves at most dt/2 of a 2 tau_max jump: sigma dt per edge.
    sigma = cfg.hip_torque_limit_total / cfg.trunk_pitch_inertia
    assert worst[3] < 3.0 * sigma * cfg.time_step
    assert worst[2] < 0.01
    assert worst[0] < 0.02 and worst[1] < 0.1
    assert z_dev < 1e-3


def test_lipfm_mismatch_shrinks_with_leg_mass():
    """The x, x_dot mismatch comes from the leg masses: lighter legs, smaller error."""
    heavy, _, _ = run_stb(SimConfig(actuator_mode='ideal'), 0.0, 0.1)
    light, _, _ = run_stb(SimConfig(actuator_mode='ideal', thigh_mass=0.1, shank_mass=0.1),
                          0.0, 0.1)
    assert light[1] < 0.5 * heavy[1]
    assert light[0] < 0.5 * heavy[0]
    assert light[1] < 0.03


def test_sea_lag_shows_in_the_pitch_rate():
    """With SEAs the pitch-rate error grows by about 2 sigma x (effective lag)."""
    ideal, _, _ = run_stb(SimConfig(actuator_mode='ideal'), 0.0, 0.1)
    sea, _, _ = run_stb(SimConfig(actuator_mode='sea'), 0.0, 0.1)
    assert sea[3] > 3.0 * ideal[3]
    sigma = 20.0 / 1.6
    lag = sea[3] / (2.0 * sigma)  # [s] effective delay per switch
    assert 0.002 < lag < 0.010


def lqr_gain(cfg: SimConfig) -> np.ndarray:
    """Return the LQR gain of the LIPFM (test-local): tau = -K s."""
    m, z0, j = cfg.total_mass, cfg.com_height, cfg.trunk_pitch_inertia
    w2 = cfg.gravity / z0
    a = np.array([[0, 1, 0, 0], [w2, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]], dtype=float)
    b = np.array([[0.0], [-1.0 / (m * z0)], [0.0], [1.0 / j]])
    q = np.diag([400.0, 10.0, 20.0, 2.0])
    r = np.array([[0.05]])
    p = solve_continuous_are(a, b, q, r)
    return (np.linalg.solve(r, b.T @ p))[0]


def simulate(cfg, controller, delta_x_dot, seconds):
    """Return the last observation after an impulse and ``seconds`` of control."""
    model = robot_model(cfg)
    with BipedPlant(cfg) as plant:
        obs = plant.reset()
        plant.apply_impulse(delta_x_dot=delta_x_dot)
        obs = plant.observe()
        for _ in range(int(round(seconds / cfg.time_step))):
            tau = controller(lipfm_state(obs))
            obs = plant.step(efforts(model, obs, tau))
            if obs.truth.fallen:
                break
        return obs


@pytest.mark.parametrize('mode', ['ideal', 'sea'])
def test_zero_hip_torque_falls(mode):
    """The stance is an unstable equilibrium: without hip torque a small impulse topples it."""
    obs = simulate(SimConfig(actuator_mode=mode), lambda s: 0.0, 0.05, 3.0)
    assert obs.truth.fallen
    assert abs(obs.truth.com_position_world[0] - obs.truth.foot_position_world[0]) > 0.05


@pytest.mark.parametrize('mode', ['ideal', 'sea'])
def test_lqr_keeps_it_standing(mode):
    cfg = SimConfig(actuator_mode=mode)
    k = lqr_gain(cfg)
    tau_max = cfg.hip_torque_limit_total
    obs = simulate(cfg, lambda s: float(np.clip(-k @ s, -tau_max, tau_max)), 0.05, 4.0)
    s = lipfm_state(obs)
    assert not obs.truth.fallen
    assert abs(s[0]) < 0.01 and abs(s[1]) < 0.01
    assert abs(s[2]) < 0.02 and abs(s[3]) < 0.02
    assert obs.truth.com_position_world[2] == pytest.approx(cfg.com_height, abs=2e-3)
