"""
Command lines and parameter files for the installed ``sim_bridge`` and ``reflex_node``.

:func:`ros_args` writes parameters as ``--ros-args -p name:=value`` items,
:func:`params_yaml` as a ROS params file for several nodes, and
:func:`launch_commands` builds the two command lines of
``sim_push_recovery.launch.py`` (the installed executables with the
installed ``config/sim.yaml`` and ``config/reflex.yaml``).
"""

from typing import Dict, List, Sequence

from hip_reflex.eval.installed import config_file, executable


def ros_args(params: Dict[str, object]) -> List[str]:
    """Return ``['-p', 'name:=value', ...]`` for ``params`` (booleans as ``true``/``false``)."""
    args = []
    for name, value in params.items():
        if isinstance(value, bool):
            text = 'true' if value else 'false'
        elif isinstance(value, float):
            text = repr(value)
        else:
            text = str(value)
        args += ['-p', f'{name}:={text}']
    return args


def params_yaml(values: dict, nodes: Sequence[str]) -> str:
    """Return a ROS params file setting ``values`` for ``/**`` and each of ``nodes``."""
    lines = []
    for section in ('/**',) + tuple(nodes):
        lines += [f"'{section}':" if section == '/**' else f'{section}:', '  ros__parameters:']
        lines += [f'    {k}: {_yaml_value(v)}' for k, v in values.items()]
    return '\n'.join(lines) + '\n'


def _yaml_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return f"'{value}'"
    return str(value)


def launch_commands(mode: str, controller: str, reflex_params: Dict[str, object],
                    sim_params: Dict[str, object]) -> Dict[str, List[str]]:
    """Return the command lines of the launch file's two processes."""
    sim = [executable('sim_bridge'), '--ros-args', '--params-file', config_file('sim.yaml'),
           *ros_args({'mode': mode, **sim_params})]
    reflex = [executable('reflex_node'), '--ros-args', '--params-file',
              config_file('reflex.yaml'),
              # `node:name` targets one node of the process (rcl's parameter rule);
              # `node.name` would be a parameter of that name on every node: ignored.
              *ros_args({'use_sim_time': True, 'primitive_generator:controller': controller,
                         **reflex_params})]
    return {'sim_bridge': sim, 'reflex_node': reflex}
