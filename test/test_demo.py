"""Smoke run of the demo path in-process (one scenario, one controller) and its CLI."""

import io
import math

from hip_reflex.eval.demo import build_parser, main, run_demo
from hip_reflex.eval.scenarios import CONTROLLERS, plan_runs, ScenarioError, SCENARIOS
import pytest


def test_plan_runs_is_data_driven():
    runs = plan_runs()
    pairs = [(r.scenario.key, r.controller.key) for r in runs]
    # Every controller on every scenario, except Pratt only on the STB push.
    assert ('STB', 'pratt') in pairs and ('UTB', 'pratt') not in pairs
    assert len(pairs) == len(SCENARIOS) * (len(CONTROLLERS) - 1) + 1
    assert [(r.scenario.key, r.controller.key) for r in plan_runs(['UTB'], ['pratt'])] == \
        [('UTB', 'pratt')]
    with pytest.raises(ScenarioError, match="unknown scenario 'XYZ'"):
        plan_runs(['XYZ'])
    with pytest.raises(ScenarioError, match="unknown controller 'pid'"):
        plan_runs(None, ['pid'])


def test_cli_refuses_bad_options(capsys, monkeypatch):
    monkeypatch.delenv('DISPLAY', raising=False)
    assert main(['--gui']) == 2
    assert 'needs a display' in capsys.readouterr().err
    assert main(['--duration', '-1']) == 2
    assert '--duration must be > 0' in capsys.readouterr().err
    args = build_parser().parse_args(['--push', '0.01', '0.1', '0.2', '0.3'])
    assert args.push == [0.01, 0.1, 0.2, 0.3]


def test_demo_in_process_writes_report_pictures_and_a_complete_bag(tmp_path):
    pytest.importorskip('rclpy')
    pytest.importorskip('pybullet')
    from hip_reflex.eval.bag import read_topics
    from hip_reflex.eval.demo_graph import GRAPH_TOPICS
    out = tmp_path / 'demo'
    stream = io.StringIO()
    (episode,) = run_demo(['ATB'], ['lqr'], out_dir=out, duration=0.4, wall_limit=60.0,
                          launch='inprocess', stream=stream)
    text = stream.getvalue()
    assert '[1/1]' in text and 'ATB' in text and str(out.resolve() / 'report.md') in text
    # The pushed state is the scenario's: trunk pitch 0.75 rad at the push.
    assert episode.t.size > 300 and abs(episode.t[0]) < 1e-3
    assert episode.theta[0] == pytest.approx(0.75, abs=0.01)
    assert episode.disturbance and 'lqr' in episode.controller
    for name in ('report.md', 'report.html', 'ATB_phase.png', 'ATB_series.png',
                 'ATB_lqr_snapshots.png'):
        assert (out / name).is_file(), name
    bag = out / 'bags' / 'ATB_lqr'
    assert (bag / 'metadata.yaml').is_file() and len(list(bag.glob('*.mcap'))) == 1
    topics = {topic for topic, _, _ in read_topics(bag)}
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        channels = {c.topic for c in reader.connections}
    assert {t for t, _ in GRAPH_TOPICS} <= channels
    assert {'/disturbance_classifier/state', '/disturbance_classifier/disturbance',
            '/primitive_generator/active'} <= channels
    assert {'/joint_states', '/sim_bridge/ground_truth', '/effort_controller/commands'} <= \
        topics
    # Something to watch in the bag: the URDF (latched) and the reflex's markers, the
    # push arrow among them once the push was detected.
    (description,) = [m for _, _, m in read_topics(bag, ['/robot_description'])]
    assert description.data.startswith('<?xml') and '<robot' in description.data
    from hip_reflex.control.scene import SHAPE_NAMES
    markers = [{mk.ns: mk for mk in m.markers} for _, _, m in read_topics(bag, ['/markers'])]
    assert len(markers) >= 20  # 20 Hz of sim time, >= 3 s standing before the push
    assert all(set(m) == set(SHAPE_NAMES) for m in markers)
    assert any(m['push'].action == 0 and m['push'].type == 0 for m in markers)  # ADD ARROW
    assert {m['primitive'].text for m in markers} == {'LQR'}  # the LQR alone commands
    md = (out / 'report.md').read_text()
    assert '| ATB | lqr |' in md and 'pitch = 0.75 rad' in md
    assert not math.isnan(episode.wall_time)


def test_demo_pushes_the_standing_robot_while_it_runs(tmp_path):
    pytest.importorskip('rclpy')
    pytest.importorskip('pybullet')
    from hip_reflex.eval.bag import read_topics
    out = tmp_path / 'demo'
    (episode,) = run_demo(['STB'], ['lqr'], out_dir=out, duration=0.6, wall_limit=60.0,
                          launch='inprocess', stream=io.StringIO(), snapshots=False)
    # The robot stood (CoM over the foot, at rest) and then got the impulse of 0.2 m/s.
    assert abs(episode.x[0]) < 2e-3 and abs(episode.theta[0]) < 0.01
    assert episode.x_dot[3] == pytest.approx(0.2, abs=0.03)
    bag = out / 'bags' / 'STB_lqr'
    impulses = list(read_topics(bag, ['/sim_bridge/impulse']))
    assert len(impulses) == 1 and impulses[0][2].twist.linear.x == pytest.approx(0.2)
    truth = [m for _, _, m in read_topics(bag, ['/sim_bridge/ground_truth'])]
    first = truth[0].header.stamp.sec + 1e-9 * truth[0].header.stamp.nanosec
    # Pushed after standing for 3 s under the reflex, not at reset (log time: sim time).
    assert impulses[0][1] * 1e-9 - first >= 2.9
