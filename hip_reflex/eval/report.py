"""
The demo report: ``report.md`` and a self-contained ``report.html``.

The report is built once as a list of blocks (heading, paragraph, table,
image) and rendered twice: Markdown with images referenced by relative path,
and HTML with every image inlined as a base64 ``data:`` URI, so the HTML page
can be mailed or opened anywhere on its own.

Per episode (scenario x controller) the table gives the disturbance, its
Table 1 case and primitive kind, T, a, b, the outcome and recovery time
(:mod:`hip_reflex.eval.recovery`), the peak hip torque, the peak trunk pitch, the final errors
and the solver time.
"""

import base64
from dataclasses import dataclass
import html
import math
from pathlib import Path
from typing import List, Sequence, Tuple

from hip_reflex.errors import InvalidInput
from hip_reflex.eval.episode import Episode, measure, outcome

HEADER = ('scenario', 'controller', 'disturbance', 'case', 'kind', 'T [s]', 'a', 'b',
          'outcome', 'recovery [s]', 'peak |tau| [N m]', 'peak |theta| [rad]',
          'final S [m/s]', 'final theta [rad]', 'final theta_dot [rad/s]', 'solve [us]')


class ReportError(InvalidInput):
    """Nothing to report, or a bad output directory."""


@dataclass(frozen=True)
class Block:
    """One piece of the report: kind 'h1', 'h2', 'p', 'table', 'image' or 'code'."""

    kind: str
    content: object


def _num(value: float, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return '-'
    return f'{value:.{digits}f}'


def episode_row(episode: Episode) -> Tuple[str, ...]:
    """Return the table row of one episode (strings, '-' where undefined)."""
    m = measure(episode)
    d = episode.disturbance
    case = d.get('case [1-8]')
    plan = episode.plan
    return (episode.scenario, episode.controller, episode.push.describe(),
            '-' if case is None else str(int(round(case))),
            plan.kind if plan is not None else '-',
            _num(plan.T) if plan is not None else '-',
            _num(plan.a) if plan is not None else '-',
            _num(plan.b) if plan is not None else '-',
            outcome(episode, m), _num(m.recovery_time), _num(m.peak_tau, 2),
            _num(m.peak_theta), _num(m.final_s, 4), _num(m.final_theta, 4),
            _num(m.final_theta_dot, 4),
            _num(plan.solve_time_us, 1) if plan is not None else '-')


def summary_table(episodes: Sequence[Episode]) -> str:
    """Return a fixed-width text table of the main numbers (for the terminal)."""
    columns = (0, 1, 3, 4, 5, 8, 9, 10, 11)
    rows = [tuple(HEADER[c] for c in columns)]
    rows += [tuple(episode_row(e)[c] for c in columns) for e in episodes]
    widths = [max(len(r[i]) for r in rows) for i in range(len(columns))]
    lines = ['  '.join(cell.ljust(w) for cell, w in zip(row, widths)) for row in rows]
    lines.insert(1, '  '.join('-' * w for w in widths))
    return '\n'.join(lines)


def build_blocks(episodes: Sequence[Episode], scenario_images: dict,
                 preamble: Sequence[str] = ()) -> List[Block]:
    """
    Assemble the report.

    Parameters
    ----------
    episodes : sequence of Episode
        In report order; ``episode.files`` may hold 'snapshot' and 'bag' paths
        relative to the report directory.
    scenario_images : dict
        ``{scenario: [(caption, relative path), ...]}`` drawn under each scenario.
    preamble : sequence of str
        Paragraphs after the title (how it was run).

    """
    if not episodes:
        raise ReportError('no episodes to report')
    blocks = [Block('h1', 'hip_reflex push-recovery demo')]
    blocks += [Block('p', text) for text in preamble]
    blocks.append(Block('p', 'Recovered: |S| < 0.01 m/s, |theta| < 0.01 rad and '
                        '|theta_dot| < 0.05 rad/s from then on (ground truth); '
                        'recovery time from the push.'))
    blocks.append(Block('h2', 'Summary'))
    blocks.append(Block('table', (HEADER, [episode_row(e) for e in episodes])))
    scenarios = list(dict.fromkeys(e.scenario for e in episodes))
    for scenario in scenarios:
        group = [e for e in episodes if e.scenario == scenario]
        blocks.append(Block('h2', f'Scenario {scenario}: {group[0].push.describe()}'))
        for caption, rel in scenario_images.get(scenario, ()):
            blocks.append(Block('image', (caption, rel)))
        for e in group:
            files = ', '.join(f'{role}: `{rel}`' for role, rel in sorted(e.files.items())
                              if role == 'bag')
            text = f'**{e.controller}**: {outcome(e, measure(e))}'
            if e.note:
                text += f' ({e.note})'
            if files:
                text += f'; {files}'
            blocks.append(Block('p', text))
            if 'snapshot' in e.files:
                blocks.append(Block('image', (f'{scenario} / {e.controller}: snapshots',
                                              e.files['snapshot'])))
    return blocks


def render_markdown(blocks: Sequence[Block]) -> str:
    """Return the Markdown text of the blocks (images by relative path)."""
    out = []
    for block in blocks:
        if block.kind == 'h1':
            out.append(f'# {block.content}\n')
        elif block.kind == 'h2':
            out.append(f'## {block.content}\n')
        elif block.kind == 'p':
            out.append(f'{block.content}\n')
        elif block.kind == 'code':
            out.append(f'```\n{block.content}\n```\n')
        elif block.kind == 'table':
            header, rows = block.content
            lines = ['| ' + ' | '.join(h.replace('|', '\\|') for h in header) + ' |',
                     '|' + '---|' * len(header)]
            lines += ['| ' + ' | '.join(c.replace('|', '\\|') for c in row) + ' |'
                      for row in rows]
            out.append('\n'.join(lines) + '\n')
        elif block.kind == 'image':
            caption, rel = block.content
            out.append(f'![{caption}]({rel})\n')
        else:
            raise ReportError(f'unknown block kind {block.kind!r}')
    return '\n'.join(out)


def _inline(text: str) -> str:
    """Escape text for HTML, rendering `code` and **bold** spans."""
    escaped = html.escape(text)
    parts = escaped.split('`')
    escaped = ''.join(f'<code>{p}</code>' if i % 2 else p for i, p in enumerate(parts))
    parts = escaped.split('**')
    return ''.join(f'<b>{p}</b>' if i % 2 else p for i, p in enumerate(parts))


def render_html(blocks: Sequence[Block], base_dir) -> str:
    """Return a self-contained HTML page; images under ``base_dir`` are inlined (base64)."""
    base_dir = Path(base_dir)
    body = []
    for block in blocks:
        if block.kind in ('h1', 'h2'):
            body.append(f'<{block.kind}>{html.escape(str(block.content))}</{block.kind}>')
        elif block.kind == 'p':
            body.append(f'<p>{_inline(str(block.content))}</p>')
        elif block.kind == 'code':
            body.append(f'<pre>{html.escape(str(block.content))}</pre>')
        elif block.kind == 'table':
            header, rows = block.content
            cells = ''.join(f'<th>{html.escape(h)}</th>' for h in header)
            lines = [f'<table><tr>{cells}</tr>']
            for row in rows:
                lines.append('<tr>' + ''.join(f'<td>{html.escape(c)}</td>' for c in row)
                             + '</tr>')
            body.append('\n'.join(lines) + '</table>')
        elif block.kind == 'image':
            caption, rel = block.content
            path = base_dir / rel
            if not path.is_file():
                raise ReportError(f'image {str(path)!r} does not exist')
            data = base64.b64encode(path.read_bytes()).decode('ascii')
            body.append(f'<figure><img alt="{html.escape(caption)}" '
                        f'src="data:image/png;base64,{data}"/>'
                        f'<figcaption>{html.escape(caption)}</figcaption></figure>')
        else:
            raise ReportError(f'unknown block kind {block.kind!r}')
    style = ('body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em}'
             'table{border-collapse:collapse;font-size:12px}td,th{border:1px solid #ccc;'
             'padding:3px 6px;text-align:right}th{background:#eee}img{max-width:100%}'
             'figure{margin:1em 0}figcaption{font-size:12px;color:#555}')
    return ('<!DOCTYPE html>\n<html><head><meta charset="utf-8"/>'
            '<title>hip_reflex push-recovery demo</title>'
            f'<style>{style}</style></head><body>\n' + '\n'.join(body) + '\n</body></html>\n')


def write_report(out_dir, episodes: Sequence[Episode], scenario_images: dict,
                 preamble: Sequence[str] = ()) -> Tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` into ``out_dir``; return both paths."""
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        raise ReportError(f'report directory {str(out_dir)!r} does not exist')
    blocks = build_blocks(episodes, scenario_images, preamble)
    md_path, html_path = out_dir / 'report.md', out_dir / 'report.html'
    md_path.write_text(render_markdown(blocks))
    html_path.write_text(render_html(blocks, out_dir))
    return md_path, html_path
