"""
The colcon install has the layout `ros2 run` and `ros2 launch` look up.

On a real Jazzy machine `ros2 run hip_reflex EXE` executes
`<prefix>/lib/hip_reflex/EXE` where `<prefix>` holds the ament index marker
`share/ament_index/resource_index/packages/hip_reflex`, and `ros2 launch
hip_reflex X.launch.py` reads `share/hip_reflex/launch/X.launch.py`. Neither
tool is on PyPI, so this test checks exactly those files in `install/`.
"""

import ast
import configparser
import os
from pathlib import Path
import re
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]
PREFIX = REPO / 'install' / 'hip_reflex'
SHARE = PREFIX / 'share' / 'hip_reflex'
# The executables of the package (docs/interfaces.md, docs/architecture.md).
EXECUTABLES = {
    'reflex_node', 'disturbance_classifier', 'primitive_generator', 'lqr_fallback',
    'sim_bridge',
}
# ROS packages (import names) the code may use, and what package.xml must name.
ROS_IMPORTS = {
    'rclpy': 'rclpy', 'ament_index_python': 'ament_index_python',
    'std_msgs': 'std_msgs', 'sensor_msgs': 'sensor_msgs',
    'geometry_msgs': 'geometry_msgs', 'nav_msgs': 'nav_msgs',
    'visualization_msgs': 'visualization_msgs',
    'diagnostic_msgs': 'diagnostic_msgs', 'trajectory_msgs': 'trajectory_msgs',
    'std_srvs': 'std_srvs', 'rosgraph_msgs': 'rosgraph_msgs',
    'rcl_interfaces': 'rcl_interfaces', 'builtin_interfaces': 'builtin_interfaces',
    'launch': 'launch', 'launch_ros': 'launch_ros',
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
    'pybullet': 'python3-pybullet-pip', 'matplotlib': 'python3-matplotlib',
    'rosbags': 'python3-rosbags-pip',
}

if not PREFIX.is_dir():
    if os.environ.get('HIP_REFLEX_REQUIRE_INSTALL'):
        raise RuntimeError(f'no colcon install at {PREFIX}: run `make test`')
    pytest.skip('no colcon install (run `make test`)', allow_module_level=True)


def console_scripts():
    """Return {name: 'module:function'} declared in setup.py."""
    tree = ast.parse((REPO / 'setup.py').read_text())
    scripts = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            match = re.fullmatch(r'\s*(\w+)\s*=\s*([\w.]+:\w+)\s*', node.value)
            if match:
                scripts[match.group(1)] = match.group(2)
    return scripts


def declared_dependencies():
    """Return the set of dependency names in package.xml (via catkin_pkg)."""
    from catkin_pkg.package import parse_package
    package = parse_package(str(REPO / 'package.xml'))
    deps = package.build_depends + package.exec_depends
    return package, {d.name for d in deps}, {d.name for d in package.test_depends}


def test_ament_index_marker_is_installed():
    marker = PREFIX / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'hip_reflex'
    assert marker.is_file(), f'missing ament index marker {marker}'


def test_share_holds_package_xml_config_and_launch():
    assert (SHARE / 'package.xml').read_text() == (REPO / 'package.xml').read_text()
    for folder, pattern in (('config', '*.yaml'), ('launch', '*.launch.py')):
        assert (SHARE / folder).is_dir(), f'missing {SHARE / folder}'
        source = sorted(p.name for p in (REPO / folder).glob(pattern))
        installed = sorted(p.name for p in (SHARE / folder).glob(pattern))
        assert installed == source, f'{folder}/: installed {installed}, source {source}'


def test_every_executable_is_installed_with_run_bit():
    scripts = console_scripts()
    unknown = set(scripts) - EXECUTABLES - {'push_demo', 'identify_model', 'sweep'}
    assert not unknown, f'unknown executables: {sorted(unknown)}'
    for name in scripts:
        exe = PREFIX / 'lib' / 'hip_reflex' / name
        assert exe.is_file(), f'{name}: not installed at {exe}'
        assert os.access(exe, os.X_OK), f'{name}: {exe} is not executable'


def test_entry_points_resolve_to_callables():
    # Import each entry point's module from the install, without running it.
    for name, target in console_scripts().items():
        module, function = target.split(':')
        code = (f'import importlib; m = importlib.import_module({module!r}); '
                f'assert callable(getattr(m, {function!r})), {name!r}; print(m.__file__)')
        out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                             timeout=60, cwd='/')
        assert out.returncode == 0, f'{name} -> {target}: {out.stderr}'
        assert out.stdout.strip().startswith(str(PREFIX)), \
            f'{name} imported {out.stdout.strip()}, not the install'


def test_package_share_directory_resolves():
    from ament_index_python.packages import get_package_share_directory
    assert Path(get_package_share_directory('hip_reflex')) == SHARE


def test_tests_run_against_the_install_not_the_source_tree():
    import hip_reflex
    assert Path(hip_reflex.__file__).is_relative_to(PREFIX), hip_reflex.__file__


def test_importing_hip_reflex_does_not_import_ros_or_heavy_modules():
    code = ('import sys, hip_reflex; '
            "print(sorted(m for m in ('rclpy', 'pybullet', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60, cwd='/')
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == '[]', f'import hip_reflex pulled in {out.stdout.strip()}'


def test_setup_cfg_puts_scripts_where_ros2_run_looks():
    cfg = configparser.ConfigParser()
    cfg.read(REPO / 'setup.cfg')
    assert cfg['develop']['script_dir'] == '$base/lib/hip_reflex'
    assert cfg['install']['install_scripts'] == '$base/lib/hip_reflex'


def test_package_xml_declares_every_ros_dependency_the_code_imports():
    package, run_deps, test_deps = declared_dependencies()
    assert package.package_format == 3
    assert any(e.tagname == 'build_type' and e.content == 'ament_python'
               for e in package.exports)
    assert {'ament_flake8', 'ament_pep257', 'python3-pytest'} <= test_deps
    imported = set()
    for folder in ('hip_reflex', 'sim_bridge', 'launch'):
        for path in (REPO / folder).rglob('*.py'):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Import):
                    imported |= {a.name.split('.')[0] for a in node.names}
                elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                    imported.add(node.module.split('.')[0])
    needed = {ROS_IMPORTS[m] for m in imported if m in ROS_IMPORTS}
    missing = needed - run_deps
    assert not missing, f'package.xml lacks <exec_depend> for {sorted(missing)}'
