"""TEMPORARY stand-in for ``spacecraft_sim.config.scenario_path`` (delete once the config
layer provides it): a scenario name or file -> the parameter file's path."""
from __future__ import annotations

from pathlib import Path

from spacecraft_sim.errors import ConfigError


def scenario_path(name_or_path) -> Path:
    """An existing file as given; else ``<name>.yaml`` in the source tree's ``config/`` or the
    installed ``<prefix>/share/spacecraft_sim/config/`` (the package being
    ``<prefix>/lib/pythonX.Y/site-packages/spacecraft_sim``); ConfigError if neither has it."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    file = p.name if p.suffix in ('.yaml', '.yml') else p.name + '.yaml'
    up = Path(__file__).resolve().parents
    dirs = [up[1] / 'config'] + ([up[4] / 'share' / 'spacecraft_sim' / 'config'] if len(up) > 4 else [])
    for d in dirs:
        if (d / file).is_file():
            return d / file
    raise ConfigError(f'scenario {name_or_path!r}: no such file, and no {file} in '
                      + ' or '.join(str(d) for d in dirs))
