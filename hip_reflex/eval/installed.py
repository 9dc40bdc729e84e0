"""
Where the installed executables and config files of ``hip_reflex`` are.

They are looked up through the ament index, as ``ros2 run`` and
``ros2 launch`` find them: ``<prefix>/lib/hip_reflex/<name>`` and
``<prefix>/share/hip_reflex/config/<name>``.  :func:`executable` and
:func:`config_file` insist on the colcon install; :func:`command` and
:func:`config_path` fall back on the source tree (``python -c`` on the
entry point, the repository's ``config/``) when nothing is installed.
"""

import os
from pathlib import Path
import sys
from typing import List, Optional

#: The directory that holds the ``hip_reflex`` package (the repository in a source checkout).
SOURCE_ROOT = Path(__file__).resolve().parents[2]

# What the ament index raises when the package is not installed: no ament_index_python,
# no such package (a LookupError), no AMENT_PREFIX_PATH or no such file (OSError).
_NOT_INSTALLED = (ImportError, LookupError, OSError, ValueError)


def installed_prefix() -> Path:
    """Return the install prefix of ``hip_reflex`` (``ros2 run``'s lookup)."""
    from ament_index_python.packages import get_package_prefix
    return Path(get_package_prefix('hip_reflex'))


def executable(name: str) -> str:
    """Return ``<prefix>/lib/hip_reflex/<name>``, as ``ros2 run hip_reflex <name>`` runs it."""
    path = installed_prefix() / 'lib' / 'hip_reflex' / name
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f'{path} is not an installed executable (colcon build first)')
    return str(path)


def config_file(name: str) -> str:
    """Return ``<prefix>/share/hip_reflex/config/<name>``."""
    path = installed_prefix() / 'share' / 'hip_reflex' / 'config' / name
    if not path.is_file():
        raise FileNotFoundError(f'{path} is not installed (colcon build first)')
    return str(path)


def command(name: str, module: str) -> List[str]:
    """Return the command line of an installed executable, or ``python -c`` on its entry point."""
    try:
        return [executable(name)]
    except _NOT_INSTALLED:
        return [sys.executable, '-c', f'import sys; from {module} import main; sys.exit(main())']


def config_path(name: str) -> Optional[Path]:
    """Return the installed ``config/<name>`` (or the source tree's), if any."""
    try:
        return Path(config_file(name))
    except _NOT_INSTALLED:
        path = SOURCE_ROOT / 'config' / name
        return path if path.is_file() else None
