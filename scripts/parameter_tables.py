"""
Write the parameter tables of docs/interfaces.md from the parameter declarations.

The nodes declare their parameters as data (``hip_reflex.nodes`` specs and
``sim_bridge.bridge_config``); this script renders them as markdown between
the ``<!-- parameters:begin -->`` / ``<!-- parameters:end -->`` markers of
docs/interfaces.md, so the page cannot drift from the code
(``test/test_readme.py`` fails when it does). Run
``python scripts/parameter_tables.py`` after changing a parameter.
"""

import argparse
from pathlib import Path
import sys

PAGE = Path(__file__).resolve().parents[1] / 'docs' / 'interfaces.md'
BEGIN, END = '<!-- parameters:begin -->', '<!-- parameters:end -->'


def _range(spec):
    low, high, choices = spec.low, spec.high, spec.choices
    if choices:
        return ' / '.join(f'`{c}`' for c in choices)
    if low is None and high is None:
        return ''
    return f'{"-inf" if low is None else f"{low:g}"} .. {"inf" if high is None else f"{high:g}"}'


def _default(value):
    if isinstance(value, bool):
        return f'`{str(value).lower()}`'
    if isinstance(value, str):
        return f"`'{value}'`"
    return f'`{value!r}`'


def table(specs, skip=()):
    """Render parameter specs (:class:`hip_reflex.param_spec.ParamSpec`) as one markdown table."""
    lines = ['| parameter | default | units | range | meaning |', '|---|---|---|---|---|']
    for spec in specs:
        if spec.name in skip:
            continue
        units = spec.units
        text = ' '.join(spec.description.split()).replace('|', '\\|')
        lines.append(f'| `{spec.name}` | {_default(spec.default)} | {units} | '
                     f'{_range(spec)} | {text} |')
    return lines


def render():
    """Return the markdown of every node's parameters."""
    from hip_reflex.nodes.classifier_node import CLASSIFIER_SPECS
    from hip_reflex.nodes.generator_node import GENERATOR_SPECS
    from hip_reflex.nodes.lqr_node import LQR_SPECS
    from hip_reflex.nodes.managed import AUTOSTART
    from hip_reflex.nodes.markers import MARKER_SPECS
    from hip_reflex.nodes.shared import SHARED_SPECS
    from sim_bridge.bridge_config import BRIDGE_PARAMETERS, sim_parameter_specs
    shared = {s.name for s in SHARED_SPECS}
    lines = [BEGIN, '',
             '### Shared by every reflex node (`/**` in `config/reflex.yaml`)', '']
    lines += table(SHARED_SPECS)
    lines += ['', '### The lifecycle: `reflex_node`, and each stage run by itself', '']
    lines += table([AUTOSTART])
    lines += ['', 'Inside `reflex_node` the stages have no `autostart` (nor lifecycle '
              'services) of their own: `reflex_node` takes them through its transitions.']
    lines += ['', '### `reflex_node` (its own: the markers)', '']
    lines += table(MARKER_SPECS)
    for title, specs in (('disturbance_classifier', CLASSIFIER_SPECS),
                         ('primitive_generator', GENERATOR_SPECS),
                         ('lqr_fallback', LQR_SPECS)):
        lines += ['', f'### `{title}`', ''] + table(specs, skip=shared)
    lines += ['', '### `sim_bridge` (`config/sim.yaml`)', ''] + table(BRIDGE_PARAMETERS)
    lines += ['', '<details><summary>Robot and actuator model of the simulated biped '
              '(read-only, <code>robot.*</code>, <code>actuators.*</code>)</summary>', '']
    lines += table(sim_parameter_specs())
    lines += ['', '</details>', '', END]
    return '\n'.join(lines)


def updated(text):
    """Return the page text with the tables between the markers replaced."""
    start, end = text.index(BEGIN), text.index(END) + len(END)
    return text[:start] + render() + text[end:]


def main(argv=None):
    """Rewrite docs/interfaces.md (or check it with --check)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--check', action='store_true', help='exit 1 if the page is stale')
    args = parser.parse_args(argv)
    text = PAGE.read_text()
    new = updated(text)
    if args.check:
        return 0 if new == text else 1
    PAGE.write_text(new)
    return 0


if __name__ == '__main__':
    sys.exit(main())
