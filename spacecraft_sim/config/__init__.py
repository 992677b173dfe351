"""The configuration: one schema (``schema.py``) for the nodes, the offline command and
campaigns; ``loader.py`` reads ROS 2 parameter files and validates them against it.

A facade: ``from spacecraft_sim.config import load_config, Config, ConfigError``.
"""
from spacecraft_sim.config.loader import (Config, ConfigError, check_value, flatten,
                                          load_config, parse_override, read_parameter_file,
                                          validate)

__all__ = ['Config', 'ConfigError', 'check_value', 'flatten', 'load_config', 'parse_override',
           'read_parameter_file', 'validate']
