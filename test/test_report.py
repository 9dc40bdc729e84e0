"""Tests of hip_reflex.eval.report: the Markdown report and the self-contained HTML page."""

import base64
import math
import re

from hip_reflex.eval.episode import Episode, measure, PlanInfo, Push
from hip_reflex.eval.plots import phase_portrait
from hip_reflex.eval.report import (build_blocks, episode_row, HEADER, render_markdown,
                                    ReportError, summary_table, write_report)
import numpy as np
import pytest

OMEGA = math.sqrt(9.81 / 0.4)


def episode(controller, s0, rate, fell=False):
    """S = s0 exp(-rate t), upright trunk; tau = -10 exp(-t)."""
    t = np.arange(0.0, 3.0, 0.001)
    zeros = np.zeros(t.size)
    e = Episode('STB', controller, Push(dx=0.005, dx_dot=0.2), OMEGA)
    e.set_truth(t, zeros, s0 * np.exp(-rate * t), zeros + 0.002, zeros, zeros + 0.4)
    e.set_commands(t, -10.0 * np.exp(-t))
    e.disturbance = {'case [1-8]': 2.0}
    e.fell = fell
    return e


def test_row_carries_the_measured_numbers():
    e = episode('lqr', 0.2, 3.0)
    e.plan = PlanInfo('STB', 0.0, 0.9, 0.25, 0.75, 42.5)
    row = dict(zip(HEADER, episode_row(e)))
    expected = math.log(0.2 / 0.01) / 3.0
    assert float(row['recovery [s]']) == pytest.approx(expected, abs=2e-3)
    assert row['outcome'] == 'recovered' and row['case'] == '2' and row['kind'] == 'STB'
    assert (row['T [s]'], row['a'], row['b'], row['solve [us]']) == ('0.900', '0.250', '0.750',
                                                                     '42.5')
    assert row['peak |tau| [N m]'] == '10.00' and row['peak |theta| [rad]'] == '0.002'
    assert row['disturbance'] == 'dx = 0.005 m, dx_dot = 0.2 m/s'
    fell = dict(zip(HEADER, episode_row(episode('pratt', 0.2, 3.0, fell=True))))
    assert fell['outcome'] == 'FELL' and fell['recovery [s]'] == '-' and fell['T [s]'] == '-'
    skipped = Episode('ATB', 'closed_loop', Push(pitch=0.75), OMEGA)
    assert dict(zip(HEADER, episode_row(skipped)))['outcome'] == 'skipped'


def test_summary_table_lines_up():
    text = summary_table([episode('lqr', 0.2, 3.0), episode('primitive_lqr', 0.2, 1.5)])
    lines = text.splitlines()
    assert len(lines) == 4 and set(lines[1]) <= {'-', ' '}
    assert lines[2].startswith('STB') and 'primitive_lqr' in lines[3]
    starts = [m.start() for m in re.finditer(r'recovered', '\n'.join(lines[2:]))]
    assert len(starts) == 2


def test_markdown_and_html(tmp_path):
    episodes = [episode('lqr', 0.2, 3.0), episode('primitive_lqr', 0.2, 1.5)]
    png = phase_portrait(episodes, tmp_path / 'STB_phase.png')
    episodes[0].files['bag'] = 'bags/STB_lqr'
    md_path, html_path = write_report(tmp_path, episodes, {'STB': [('phase', png.name)]},
                                      ['preamble text'])
    md = md_path.read_text()
    assert '![phase](STB_phase.png)' in md and 'preamble text' in md
    assert '`bags/STB_lqr`' in md
    # Table: a header row, the separator and one row per episode, all with equal columns.
    table = [line for line in md.splitlines() if line.startswith('|')]
    assert len(table) == 2 + len(episodes)
    widths = {len(re.split(r'(?<!\\)\|', line)) for line in table}
    assert widths == {len(HEADER) + 2}
    page = html_path.read_text()
    sources = re.findall(r'<img [^>]*src="([^"]+)"', page)
    assert len(sources) == 1 and sources[0].startswith('data:image/png;base64,')
    assert base64.b64decode(sources[0].split(',', 1)[1]) == png.read_bytes()
    assert '<code>bags/STB_lqr</code>' in page
    rec = measure(episodes[1]).recovery_time
    assert f'{rec:.3f}' in page and f'{rec:.3f}' in md


def test_report_errors(tmp_path):
    with pytest.raises(ReportError, match='no episodes'):
        build_blocks([], {})
    with pytest.raises(ReportError, match='does not exist'):
        write_report(tmp_path / 'missing', [episode('lqr', 0.2, 3.0)], {})
    with pytest.raises(ReportError, match="image .*nope.png' does not exist"):
        write_report(tmp_path, [episode('lqr', 0.2, 3.0)], {'STB': [('x', 'nope.png')]})
    assert '# hip_reflex' in render_markdown(build_blocks([episode('lqr', 0.2, 3.0)], {}))
