"""ROS 2 message definitions as rosbag2 stores them, and their type hashes.

``message_definition('pkg/msg/Type')`` returns what rosbag2's LocalMessageDefinitionSource
produces: the type's own ``.msg`` text, then for each nested type (depth first, sorted, each
once) a line of 80 ``=``, ``MSG: pkg/Type`` and its text; ``.idl`` files as the fallback.
Definitions are found through the ament index or the interpreter's ``share/`` directories.
"""
from __future__ import annotations

import importlib.util
import json
import os
import re
import sys
from pathlib import Path
from typing import Dict, List, Optional

from spacecraft_sim.bag.errors import BagError

SEPARATOR = '=' * 80


_PRIMITIVES = {
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
}
# Same expressions as rosbag2_cpp: first word of a line (optionally with [..]) before a space.
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_IDL_INCLUDE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)')
_TYPE_NAME = re.compile(r'^([a-zA-Z][a-zA-Z0-9_]*)/(?:([a-zA-Z][a-zA-Z0-9_]*)/)?'
                        r'([a-zA-Z][a-zA-Z0-9_]*)$')


def _split_type(msgtype: str) -> tuple:
    match = _TYPE_NAME.match(msgtype)
    if not match:
        raise BagError(f'message type {msgtype!r} is not of the form pkg/msg/Type')
    return match.group(1), match.group(2) or 'msg', match.group(3)


def _share_dirs(package: str) -> List[Path]:
    """Candidate share/<package> directories: ament index first, then the interpreter's."""
    dirs: List[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory
        dirs.append(Path(get_package_share_directory(package)))
    except Exception:  # not importable, AMENT_PREFIX_PATH unset, or package not indexed
        pass
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / 'share' / package)
    dirs.append(Path(sys.prefix) / 'share' / package)
    try:  # the wheels put <prefix>/lib/pythonX.Y/site-packages/<pkg>/ next to <prefix>/share
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.origin:
        dirs.append(Path(spec.origin).resolve().parents[4] / 'share' / package)
    unique = []
    for d in dirs:
        if d not in unique:
            unique.append(d)
    return unique


def _interface_file(package: str, namespace: str, name: str, ext: str) -> Optional[Path]:
    for share in _share_dirs(package):
        candidate = share / namespace / f'{name}{ext}'
        if candidate.is_file():
            return candidate
    return None


def message_definition(msgtype: str) -> tuple:
    """Complete definition of ``msgtype`` as rosbag2 stores it: ``(encoding, text)``.

    ``encoding`` is ``'ros2msg'`` (``.msg`` files found) or ``'ros2idl'`` (fallback to the
    ``.idl`` files, as rosbag2 does). Raises :class:`BagError` when neither is found.
    """
    try:
        return 'ros2msg', _full_text(msgtype, '.msg')
    except _NotFound:
        pass
    try:
        pkg, ns, name = _split_type(msgtype)
        return 'ros2idl', f'{SEPARATOR}\nIDL: {pkg}/{ns}/{name}\n' + _full_text(msgtype, '.idl')
    except _NotFound as err:
        raise BagError(f'no .msg or .idl definition found for {err} (searched share/ of the '
                       f'ament index, AMENT_PREFIX_PATH and {sys.prefix})') from None


class _NotFound(Exception):
    pass


def _full_text(root: str, ext: str) -> str:
    seen = set()
    cache: Dict[str, tuple] = {}

    def load(msgtype: str) -> tuple:
        if msgtype not in cache:
            pkg, ns, name = _split_type(msgtype)
            path = _interface_file(pkg, ns, name, ext)
            if path is None:
                raise _NotFound(msgtype)
            text = path.read_text(encoding='utf-8')
            if ext == '.msg':
                deps = set()
                for field_type in _MSG_FIELD_TYPE.findall(text):
                    if field_type in _PRIMITIVES:
                        continue
                    deps.add(field_type if '/' in field_type else f'{pkg}/{field_type}')
            else:
                deps = set(_IDL_INCLUDE.findall(text))
            cache[msgtype] = (text, sorted(deps))
        return cache[msgtype]

    def append(msgtype: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f'maximum recursion depth resolving the definition of {root}')
        text, deps = load(msgtype)
        parts = [text]
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                kind = 'MSG' if ext == '.msg' else 'IDL'
                parts.append(f'\n{SEPARATOR}\n{kind}: {dep}\n')
                parts.append(append(dep, depth - 1))
        return ''.join(parts)

    return append(root, 50)


def type_description_hash(msgtype: str) -> str:
    """RIHS01 type hash from the ``.json`` type description the wheels ship ('' if absent)."""
    try:
        pkg, ns, name = _split_type(msgtype)
    except BagError:
        return ''
    path = _interface_file(pkg, ns, name, '.json')
    if path is None:
        return ''
    try:
        hashes = json.loads(path.read_text(encoding='utf-8')).get('type_hashes', [])
    except (OSError, ValueError):
        return ''
    for entry in hashes:
        if entry.get('type_name') == f'{pkg}/{ns}/{name}':
            return str(entry.get('hash_string', ''))
    return ''
