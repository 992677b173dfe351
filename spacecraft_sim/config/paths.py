"""Where scenario files are found: :func:`scenario_path` turns a path or a scenario name into
the parameter file to read, so the offline command, the studies and the ROS nodes work from
any working directory.

Search order for a name (``flexible_clearance``, ``flexible_clearance.yaml`` or
``config/flexible_clearance.yaml``) that is not an existing path:

1. ``config/`` of the source tree holding this package, when the package runs from one (a
   checkout uses its own scenario files, not those of an earlier install);
2. ``<prefix>/share/spacecraft_sim/config/`` for each prefix of ``AMENT_PREFIX_PATH``, in
   order (colcon install spaces);
3. ``<sys.prefix>/share/spacecraft_sim/config/`` (``pip install``: setup.py installs the
   scenario files there).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

from spacecraft_sim.errors import ConfigError

PACKAGE = 'spacecraft_sim'
SOURCE_CONFIG = Path(__file__).resolve().parents[2] / 'config'


def search_dirs() -> list[Path]:
    """The directories searched for a scenario name, in order (existing or not)."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    dirs = [SOURCE_CONFIG] if SOURCE_CONFIG.is_dir() else []
    dirs += [Path(p) / 'share' / PACKAGE / 'config' for p in prefixes]
    dirs.append(Path(sys.prefix) / 'share' / PACKAGE / 'config')
    unique: list[Path] = []
    for d in dirs:
        if d not in unique:
            unique.append(d)
    return unique


def scenario_path(name_or_path: str | os.PathLike) -> Path:
    """The parameter file of a scenario: the path as given if it exists; otherwise, for a
    relative path or a name, the file of that name (``.yaml`` added when there is no suffix)
    in the first of :func:`search_dirs` that holds it. ConfigError names where it looked."""
    given = Path(name_or_path).expanduser()
    if given.exists():
        return given
    if given.is_absolute():
        raise ConfigError(f'cannot read configuration file {str(given)!r}: no such file.')
    name = given.name if given.suffix in ('.yaml', '.yml') else given.name + '.yaml'
    dirs = search_dirs()
    for d in dirs:
        if (d / name).is_file():
            return d / name
    raise ConfigError(f'cannot find configuration file {str(name_or_path)!r}: it is not a file '
                      f'relative to {os.getcwd()!r}, and no {name!r} is in '
                      + ', '.join(repr(str(d)) for d in dirs) + '.')
