"""
Real-time factor of the simulated SEA biped without ROS, and the SEA bandwidth.

``BipedPlant.step`` at the 1 ms physics step (target >= 20x real time), with
SEA and with ideal actuators, while a small standing stabiliser (LQR on the
ground-truth LIPFM state, knee height PD) keeps the robot up; only the
``step`` calls are timed. Also the bare ``pybullet.stepSimulation`` of the same
robot, and the locked-joint torque bandwidth of the default hip and knee SEAs
(``sim_bridge.sea.measure_torque_bandwidth``). Usage::

    python benchmarks/bench_sim.py [--runs 7] [--steps 3000] [--json out.json]
"""

import argparse
import json
import os
from pathlib import Path
import statistics
import sys
import time

from machine import cpu_model


REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def stabiliser(cfg):
    """Return ``controller(obs) -> efforts``: LQR hips, knee height PD (massless legs)."""
    import numpy as np
    from scipy.linalg import solve_continuous_are
    m, z0, j = cfg.total_mass, cfg.com_height, cfg.trunk_pitch_inertia
    a = np.array([[0, 1, 0, 0], [cfg.gravity / z0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]],
                 dtype=float)
    b = np.array([[0.0], [-1.0 / (m * z0)], [0.0], [1.0 / j]])
    q, r = np.diag([400.0, 10.0, 20.0, 2.0]), np.array([[0.05]])
    gain = np.linalg.solve(r, b.T @ solve_continuous_are(a, b, q, r))[0]
    tau_max = cfg.hip_torque_limit_total
    l2 = cfg.shank_length

    def controller(obs):
        tr = obs.truth
        x = tr.com_position_world[0] - tr.foot_position_world[0]
        s = np.array([x, tr.com_velocity_world[0], tr.trunk_pitch, tr.trunk_pitch_rate])
        tau = float(np.clip(-gain @ s, -tau_max, tau_max))
        z = tr.com_position_world[2]
        fz = m * (cfg.gravity + 400.0 * (z0 - z) - 40.0 * tr.com_velocity_world[2])
        fx = (x * fz - tau) / z
        qpos = obs.joints.position
        phi2 = tr.trunk_pitch + qpos[0] + qpos[1]
        knee = 0.5 * (l2 * np.cos(phi2) * fx - l2 * np.sin(phi2) * fz)
        return [-0.5 * tau, knee, -0.5 * tau, knee]

    return controller


def bench_plant(mode, runs, steps):
    """
    Return per-run real-time factors (wall and CPU time), per-step wall times [s].

    The CPU-time factor (``time.process_time``; PyBullet DIRECT runs in this
    process) excludes preemption by other processes on a shared machine.
    """
    from sim_bridge.config import SimConfig
    from sim_bridge.plant import BipedPlant
    cfg = SimConfig(actuator_mode=mode)
    controller = stabiliser(cfg)
    rtfs, cpu_rtfs, per_step, fallen = [], [], [], 0
    with BipedPlant(cfg) as plant:
        for _ in range(runs):
            obs = plant.reset(x_dot=0.05)
            wall = cpu = 0.0
            for _ in range(steps):
                u = controller(obs)
                c0 = time.process_time()
                t0 = time.perf_counter()
                obs = plant.step(u)
                dt = time.perf_counter() - t0
                cpu += time.process_time() - c0
                wall += dt
                per_step.append(dt)
            fallen += bool(obs.truth.fallen)
            rtfs.append(steps * plant.time_step / wall)
            cpu_rtfs.append(steps * plant.time_step / cpu)
    return rtfs, cpu_rtfs, per_step, fallen


def bench_bare(runs, steps):
    """Return per-run real-time factors of ``stepSimulation`` alone (same robot)."""
    from sim_bridge.plant import BipedPlant
    rtfs = []
    with BipedPlant() as plant:
        p, cid = plant._p, plant.client_id  # noqa: SLF001 - benchmark of the engine
        for _ in range(runs):
            plant.reset()
            t0 = time.perf_counter()
            for _ in range(steps):
                p.stepSimulation(physicsClientId=cid)
            rtfs.append(steps * plant.time_step / (time.perf_counter() - t0))
    return rtfs


def main(argv=None):
    """Run the benchmark, print it, optionally write JSON."""
    import numpy as np
    from sim_bridge.config import SimConfig
    from sim_bridge.sea import measure_torque_bandwidth
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--runs', type=int, default=7)
    parser.add_argument('--steps', type=int, default=3000)
    parser.add_argument('--json', type=Path, default=None)
    args = parser.parse_args(argv)
    if args.runs < 1 or args.steps < 10:
        parser.error('--runs must be >= 1 and --steps >= 10')
    result = {
        'title': 'Simulated SEA biped without ROS (BipedPlant.step, 1 ms step)',
        'command': f'python benchmarks/bench_sim.py --runs {args.runs} --steps {args.steps}',
        'cpu': cpu_model(), 'cores': os.cpu_count(), 'runs': args.runs, 'steps': args.steps,
        'target_rtf': 20.0,
    }
    load = os.getloadavg()
    result['load_average_1min_before'] = load[0]
    print(f'CPU: {result["cpu"]} ({result["cores"]} cores, load average {load[0]:.2f}); '
          f'{args.runs} runs x {args.steps} steps')
    rows = []
    for mode in ('sea', 'ideal'):
        rtfs, cpu_rtfs, per_step, fallen = bench_plant(mode, args.runs, args.steps)
        us = np.asarray(per_step) * 1e6
        row = {'mode': mode, 'rtf_median': statistics.median(rtfs),
               'rtf_min': min(rtfs), 'rtf_max': max(rtfs),
               'rtf_cpu_time_median': statistics.median(cpu_rtfs),
               'rtf_of_median_step': 1e-3 * 1e6 / float(np.median(us)),
               'step_us_median': float(np.median(us)),
               'step_us_p99': float(np.percentile(us, 99)), 'fallen_runs': fallen}
        rows.append(row)
        print(f'{mode:6s}: real-time factor median {row["rtf_median"]:.1f}x '
              f'(min {row["rtf_min"]:.1f}x, max {row["rtf_max"]:.1f}x; '
              f'{row["rtf_of_median_step"]:.1f}x at the median step time, '
              f'{row["rtf_cpu_time_median"]:.1f}x per CPU second), '
              f'step median {row["step_us_median"]:.1f} us, '
              f'p99 {row["step_us_p99"]:.1f} us, fallen runs {fallen}')
    bare = bench_bare(args.runs, args.steps)
    result['bare_stepSimulation_rtf_median'] = statistics.median(bare)
    print(f'bare stepSimulation: real-time factor median {statistics.median(bare):.1f}x')
    result['modes'] = rows
    result['rtf_median_sea'] = rows[0]['rtf_median']
    result['meets_target'] = rows[0]['rtf_median'] >= 20.0
    cfg = SimConfig()
    bw_rows = []
    for name, params in (('hip', cfg.hip_actuator), ('knee', cfg.knee_actuator)):
        bw = measure_torque_bandwidth(params, cfg.time_step)
        bw_rows.append({'joint': name, 'bandwidth_hz': bw.bandwidth_hz,
                        'rise_time_ms': 1e3 * bw.rise_time_s, 'overshoot': bw.overshoot,
                        'step_nm': bw.step_amplitude})
        print(f'SEA {name}: -3 dB bandwidth {bw.bandwidth_hz:.1f} Hz (locked joint, '
              f'small signal); step {bw.step_amplitude:.0f} N m: 10-90 % rise '
              f'{1e3 * bw.rise_time_s:.1f} ms, overshoot {100 * bw.overshoot:.1f} %')
    result['sea_bandwidth'] = bw_rows
    result['load_average_1min_after'] = os.getloadavg()[0]
    result['notes'] = ('Only BipedPlant.step is timed (the stabiliser runs outside the timed '
                       'region). The machine is shared (see the load average): the real-time '
                       'factor of a run includes preemption by other processes; the ones at '
                       'the median step time and per CPU second (process_time) mostly do '
                       'not. Medians over runs.')
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
