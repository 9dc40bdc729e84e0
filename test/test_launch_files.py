"""
The launch files compile and everything they reference is installed.

``launch`` and ``launch_ros`` are not on PyPI, so the files cannot run here.
This test parses them: they compile, define ``generate_launch_description``,
import only the standard launch API, and every executable and package file

they name exists in the package (source) and in the colcon install.
"""

import ast
import os
from pathlib import Path
import re

import pytest

REPO = Path(__file__).resolve().parents[1]
PREFIX = REPO / 'install' / 'hip_reflex'
SHARE = PREFIX / 'share' / 'hip_reflex'
LAUNCH_FILES = sorted((REPO / 'launch').glob('*.launch.py'))
ALLOWED_IMPORTS = {'os', 'ament_index_python', 'launch', 'launch_ros'}


def console_scripts():
    """Return the executable names declared in setup.py."""
    tree = ast.parse((REPO / 'setup.py').read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            match = re.fullmatch(r'\s*(\w+)\s*=\s*[\w.]+:\w+\s*', node.value)
            if match:
                names.add(match.group(1))
    return names


def referenced(tree):
    """Return (executables, package files) a launch file names."""
    executables, files = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == 'executable':
            assert isinstance(node.value, ast.Constant), 'executable must be a literal'
            executables.add(node.value.value)
        if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and node.value.endswith(('.yaml', '.urdf')):
            files.add(node.value)
        if isinstance(node, ast.keyword) and node.arg == 'package':
            assert node.value.value == 'hip_reflex'
    return executables, files


def test_the_two_launch_files_exist():
    names = {p.name for p in LAUNCH_FILES}
    assert {'reflex.launch.py', 'sim_push_recovery.launch.py'} <= names


@pytest.mark.parametrize('path', LAUNCH_FILES, ids=lambda p: p.name)
def test_launch_file_compiles_and_uses_only_the_launch_api(path):
    source = path.read_text()
    compile(source, str(path), 'exec')
    tree = ast.parse(source)
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert 'generate_launch_description' in functions
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules = {a.name.split('.')[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            modules = {node.module.split('.')[0]}
        else:
            continue
        assert modules <= ALLOWED_IMPORTS, f'{path.name} imports {modules}'


@pytest.mark.parametrize('path', LAUNCH_FILES, ids=lambda p: p.name)
def test_referenced_executables_and_files_exist_in_the_package(path):
    executables, files = referenced(ast.parse(path.read_text()))
    assert executables, f'{path.name} starts no node'
    missing = executables - console_scripts()
    assert not missing, f'{path.name}: executables not in setup.py: {missing}'
    for name in files:
        assert (REPO / 'config' / name).is_file(), f'{path.name}: no config/{name}'


@pytest.mark.parametrize('path', LAUNCH_FILES, ids=lambda p: p.name)
def test_referenced_executables_and_files_are_installed(path):
    if not PREFIX.is_dir():
        if os.environ.get('HIP_REFLEX_REQUIRE_INSTALL'):
            raise RuntimeError(f'no colcon install at {PREFIX}: run `make test`')
        pytest.skip('no colcon install (run `make test`)')
    assert (SHARE / 'launch' / path.name).read_text() == path.read_text()
    executables, files = referenced(ast.parse(path.read_text()))
    for name in executables:
        exe = PREFIX / 'lib' / 'hip_reflex' / name
        assert exe.is_file() and os.access(exe, os.X_OK), f'{name} not installed at {exe}'
    for name in files:
        assert (SHARE / 'config' / name).read_text() == (REPO / 'config' / name).read_text()


def test_reflex_launch_remaps_the_interface_topics_relative_to_the_namespace():
    source = (REPO / 'launch' / 'reflex.launch.py').read_text()
    for topic in ('joint_states', 'imu/data', 'effort_controller/commands'):
        assert f"('{topic}', LaunchConfiguration(" in source, topic


def test_the_simulation_launch_puts_a_robot_and_its_clock_under_one_namespace():
    source = (REPO / 'launch' / 'sim_push_recovery.launch.py').read_text()
    assert source.count("namespace=LaunchConfiguration('namespace')") == 2
    assert "clock = [('/clock', 'clock')]" in source and 'remappings=clock' in source
