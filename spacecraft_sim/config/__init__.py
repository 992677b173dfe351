"""The configuration: one schema (``schema.py``) for the nodes, the offline command and
campaigns; ``loader.py`` reads ROS 2 parameter files and validates them against it (every
rule between keys is checked there, once); ``paths.py`` finds scenario files by name;
``materials.py`` holds the joint materials' elastic constants.

A facade: ``from spacecraft_sim.config import load_config, scenario_path, Config, ConfigError``.
"""
from spacecraft_sim.config.loader import (Config, ConfigError, check_value, flatten,
                                          load_config, parse_override, read_parameter_file,
                                          validate)
from spacecraft_sim.config.materials import MATERIALS
from spacecraft_sim.config.paths import scenario_path

__all__ = ['Config', 'ConfigError', 'MATERIALS', 'check_value', 'flatten', 'load_config',
           'parse_override', 'read_parameter_file', 'scenario_path', 'validate']
