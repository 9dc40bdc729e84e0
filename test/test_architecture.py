"""
The layout's rules: layers, no cycles, module size, a light entry point, a page that matches.

The layers of ``hip_reflex`` (docs/architecture.md), lowest first: ``model``,
``estimation``, ``planning``, ``control``, ``nodes``; ``eval`` is tooling on
top.  A module may import its own layer and the layers below it, never one
above; nothing but ``eval`` imports ``eval``.  These rules are read from the
source (``ast``), so they hold for the files in the repository.
"""

import ast
from pathlib import Path
import re
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]
#: Layers, lowest first; the top-level modules (errors, _checks, __init__) are shared.
LAYERS = ('model', 'estimation', 'planning', 'control', 'nodes', 'eval')
MAX_LINES = 450


def _module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def _imports(path: Path):
    """Yield the modules (package-internal, absolute) that ``path`` imports."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module
            for alias in node.names:
                yield f'{node.module}.{alias.name}'
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name


def _graph(package: str):
    """Return {module: set of modules of the package it imports} for ``package``."""
    paths = sorted((REPO / package).rglob('*.py'))
    modules = {_module_name(p): p for p in paths}
    graph = {}
    for name, path in modules.items():
        graph[name] = {m for m in _imports(path) if m in modules and m != name}
    return graph


def _layer(module: str):
    parts = module.split('.')
    return parts[1] if len(parts) > 2 and parts[1] in LAYERS else None


def test_every_module_is_in_a_layer_or_shared():
    shared = {'hip_reflex', 'hip_reflex.errors', 'hip_reflex._checks', 'hip_reflex.param_spec'}
    loose = [m for m in _graph('hip_reflex') if _layer(m) is None and m not in shared
             and m.split('.')[-1] not in LAYERS]
    assert loose == [], f'modules outside the layers: {loose}'


def test_no_module_imports_a_layer_above_its_own():
    offences = []
    for module, deps in _graph('hip_reflex').items():
        own = _layer(module)
        if own is None:
            continue
        for dep in deps:
            other = _layer(dep)
            if other is not None and LAYERS.index(other) > LAYERS.index(own):
                offences.append(f'{module} imports {dep}')
    assert offences == []


@pytest.mark.parametrize('package', ['hip_reflex', 'sim_bridge'])
def test_no_import_cycles(package):
    graph = _graph(package)
    # Cycles between modules; a package's __init__ importing its own modules is not one.
    graph = {m: {d for d in deps if not m.startswith(d + '.') and not d.startswith(m + '.')}
             for m, deps in graph.items()}
    state, cycles = {}, []

    def visit(node, stack):
        state[node] = 'open'
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 'open':
                cycles.append(stack[stack.index(dep):] + [dep])
            elif dep not in state:
                visit(dep, stack + [dep])
        state[node] = 'done'

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert cycles == [], f'import cycles: {cycles}'


def test_the_reflex_entry_point_loads_no_simulator_plotting_or_bag_library():
    code = ('import sys; import hip_reflex.nodes.reflex_node; '
            "print(sorted(m for m in ('pybullet', 'matplotlib', 'mcap', 'rosbags', "
            "'hip_reflex.eval') if m in sys.modules))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120, cwd='/')
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == '[]', f'reflex_node pulled in {out.stdout.strip()}'


def test_the_architecture_page_lists_exactly_the_modules():
    """docs/architecture.md's module map names every module of its folder, and no other."""
    text = (REPO / 'docs' / 'architecture.md').read_text()
    sections = re.split(r'^### `([\w/]+)/`\s*$', text, flags=re.M)
    listed = {folder: set(re.findall(r'`(\w+\.py)`', body))
              for folder, body in zip(sections[1::2], sections[2::2])}
    folders = ['hip_reflex/' + layer for layer in LAYERS] + ['sim_bridge']
    assert sorted(listed) == sorted(folders)
    for folder in folders:
        present = {p.name for p in (REPO / folder).glob('*.py') if p.name != '__init__.py'}
        assert listed[folder] == present, (
            f'{folder}: not on the page {sorted(present - listed[folder])}, '
            f'on the page but absent {sorted(listed[folder] - present)}')


@pytest.mark.parametrize('package', ['hip_reflex', 'sim_bridge'])
def test_no_module_over_the_size_limit(package):
    long = {str(p.relative_to(REPO)): n for p in sorted((REPO / package).rglob('*.py'))
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert long == {}, f'modules over {MAX_LINES} lines: {long}'


def test_the_project_cites_no_outside_design_document_and_no_issue_numbers():
    """The design lives in docs/: no DESIGN.md, no "issue N" in the code, docs or README."""
    pattern = re.compile(r'DESIGN\.md|\bDESIGN \d|\bissues? #?\d+', re.I)
    hits = []
    for folder in ('hip_reflex', 'sim_bridge', 'docs'):
        for path in sorted((REPO / folder).rglob('*')):
            if path.suffix in ('.py', '.md') and pattern.search(path.read_text()):
                hits.append(str(path.relative_to(REPO)))
    if pattern.search((REPO / 'README.md').read_text()):
        hits.append('README.md')
    assert hits == []
