"""
The schemas of a rosbag2 MCAP file: message definitions and type hashes of installed types.

A schema is named ``pkg/msg/Type`` and its data, encoding ``'ros2msg'``, is
the type's ``.msg`` text followed by every dependency's text, each after a
line of 80 ``=`` and ``MSG: pkg/msg/Type`` (rosbag2's
``LocalMessageDefinitionSource`` format).  A channel's ``topic_type_hash``
is the RIHS01 hash of its type, read from the ``.json`` type description
that ROS 2 Jazzy installs next to each ``.msg``.

The ``.msg`` files are looked up under ``share/<pkg>/msg/`` of every prefix
in ``AMENT_PREFIX_PATH`` and of the running Python's prefix (the venv).
:class:`BagError` is the error of the whole bag writer.
"""

import json
import os
from pathlib import Path
import re
import sys
from typing import Dict, List, Optional

from hip_reflex.errors import InvalidInput

__all__ = ['BagError', 'DEFINITION_SEPARATOR', 'PRIMITIVE_TYPES', 'message_definition',
           'normalize_type_name', 'type_hash']

#: rosbag2's separator between the definitions of a schema.
DEFINITION_SEPARATOR = '=' * 80
#: Fields of a .msg whose type needs no definition of its own.
PRIMITIVE_TYPES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))

_TYPE_RE = re.compile(r'^([A-Za-z][A-Za-z0-9_]*)/(?:msg/)?([A-Za-z][A-Za-z0-9_]*)$')
_CONSTANT_RE = re.compile(r'^\S+\s+[A-Za-z][A-Za-z0-9_]*\s*=')


class BagError(InvalidInput):
    """A bad topic, type, message or time given to the bag writer (the message names it)."""


def normalize_type_name(type_name: str) -> str:
    """
    Return ``pkg/msg/Type`` for ``pkg/msg/Type`` or ``pkg/Type``.

    Raises
    ------
    BagError
        If ``type_name`` is not a message type name.

    """
    match = _TYPE_RE.match(type_name) if isinstance(type_name, str) else None
    if match is None:
        raise BagError(f'not a ROS message type name: {type_name!r} (expected pkg/msg/Type)')
    return f'{match.group(1)}/msg/{match.group(2)}'


def _share_dirs() -> List[Path]:
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    seen, out = set(), []
    for prefix in prefixes:
        share = Path(prefix) / 'share'
        if share not in seen:
            seen.add(share)
            out.append(share)
    return out


def _interface_file(type_name: str, suffix: str) -> Optional[Path]:
    package, _, name = normalize_type_name(type_name).split('/')
    for share in _share_dirs():
        path = share / package / 'msg' / f'{name}{suffix}'
        if path.is_file():
            return path
    return None


def _field_types(text: str, package: str) -> List[str]:
    """Return the complex types (``pkg/msg/Type``) used by the fields of a .msg text."""
    found = []
    for raw in text.splitlines():
        line = raw.split('#', 1)[0].strip()
        if not line:
            continue
        if _CONSTANT_RE.match(line):
            continue  # a constant: 'int8 NAME=1'
        type_token = line.split()[0]
        base = re.sub(r'\[.*\]$', '', type_token)
        base = re.sub(r'<=\d+$', '', base)
        if base in PRIMITIVE_TYPES:
            continue
        if base == 'Header':
            found.append('std_msgs/msg/Header')
        elif '/' in base:
            found.append(normalize_type_name(base))
        else:
            found.append(f'{package}/msg/{base}')
    return found


def message_definition(type_name: str) -> str:
    """
    Return the ``ros2msg`` schema text of a message type with all its dependencies.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type`` (or ``pkg/Type``).

    Returns
    -------
    str
        The type's ``.msg`` text, then for each dependency (depth first, once)
        a separator line, ``MSG: pkg/msg/Dep`` and its ``.msg`` text.

    Raises
    ------
    BagError
        If the ``.msg`` file of the type or of a dependency is not installed.

    """
    root = normalize_type_name(type_name)
    order: List[str] = []
    texts: Dict[str, str] = {}

    def visit(name: str) -> None:
        if name in texts:
            return
        path = _interface_file(name, '.msg')
        if path is None:
            raise BagError(f'no .msg definition of {name!r} under share/ of '
                           f'{[str(s) for s in _share_dirs()]}')
        texts[name] = path.read_text()
        order.append(name)
        for dep in _field_types(texts[name], name.split('/')[0]):
            visit(dep)

    visit(root)
    parts = [texts[root].rstrip('\n')]
    for name in order[1:]:
        parts.append(f'{DEFINITION_SEPARATOR}\nMSG: {name}\n{texts[name].rstrip()}')
    return '\n'.join(parts) + '\n'


def type_hash(type_name: str) -> str:
    """Return the RIHS01 type hash from the installed ``.json`` description ('' if none)."""
    name = normalize_type_name(type_name)
    path = _interface_file(name, '.json')
    if path is None:
        return ''
    try:
        hashes = json.loads(path.read_text()).get('type_hashes', [])
    except ValueError:
        return ''
    for entry in hashes:
        if entry.get('type_name') == name:
            return str(entry.get('hash_string', ''))
    return ''
