"""
Dynamics of the simulated biped against the LIPFM (DESIGN.md 4.1-4.3).

* zero hip torque after a small impulse: the robot falls (unstable stance);
* a test-local LQR on (x, x_dot, theta, theta_dot) keeps it up;
* ideal actuators + knee height hold (hip_reflex.virtual_leg) + an STB
  bang-bang-bang hip torque: the simulated state follows the LIPFM closed form
  within the tolerances below, and the mismatch shrinks with the leg mass.

The knee height hold is H4's ``hip_reflex.virtual_leg.joint_efforts``; the STB
primitive is hand-written here (a = 1/4, b = 3/4, T from a bracketed root of
S(T) = 0 with the closed form of DESIGN.md 4.2), independent of hip_reflex's
solver.
"""

import math

from hip_reflex.robot_model import RobotModel
from hip_reflex.virtual_leg import joint_efforts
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
    """Closed-form LIPFM with piecewise-constant torque (test-local, DESIGN 4.3)."""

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

    def stb(self, s0, T, t, sign):
        """Return (state at t, torque at t) for the STB primitive a = 1/4, b = 3/4."""
        segs = ((0.0, 0.25 * T, sign), (0.25 * T, 0.75 * T, -sign), (0.75 * T, T, sign))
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
            s = self.stb(s0, T, T, sign)[0]
            return self.w * s[0] + s[1]

        grid = np.linspace(0.01, 3.0, 300)
        vals = [s_end(T) for T in grid]
        for i in range(len(grid) - 1):
            if vals[i] * vals[i + 1] < 0.0:
                return brentq(s_end, grid[i], grid[i + 1], xtol=1e-12)
        raise AssertionError('no STB duration found')


def run_stb(cfg: SimConfig, x0: float, xd0: float):
    """Return the max |sim - LIPFM| per state over the primitive, and T."""
    lip = Lipfm(cfg)
    s0 = np.array([x0, xd0, 0.0, 0.0])
    T = lip.stb_duration(s0)
    sign = 1.0 if lip.w * x0 + xd0 > 0 else -1.0
    model = robot_model(cfg)
    with BipedPlant(cfg) as plant:
        obs = plant.reset(x=x0, x_dot=xd0)
        worst = np.zeros(4)
        z_dev = 0.0
        n = int(round(T / cfg.time_step))
        for _ in range(n):
            # Torque of the primitive at mid-step (the switching times fall
            # inside steps; this halves the quantisation error).
            tau = lip.stb(s0, T, obs.time + 0.5 * cfg.time_step, sign)[1]
            obs = plant.step(efforts(model, obs, tau))
            ref = lip.stb(s0, T, obs.time, sign)[0]
            worst = np.maximum(worst, np.abs(lipfm_state(obs) - ref))
            z_dev = max(z_dev, abs(obs.truth.com_position_world[2] - cfg.com_height))
        assert not obs.truth.fallen
    return worst, z_dev, T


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
