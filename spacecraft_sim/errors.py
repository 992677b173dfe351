"""The package's errors: one base, one class per layer that raises them.

Every error a user can meet derives from :class:`SpacecraftSimError`, so a caller can catch
the package's failures in one place and leave programming errors alone.
"""
from __future__ import annotations


class SpacecraftSimError(Exception):
    """Base of every error raised by spacecraft_sim."""


class ConfigError(SpacecraftSimError, ValueError):
    """A configuration value is missing, unknown, of the wrong type or out of range; the
    message names the parameter, the value and the allowed range."""


class SolverError(SpacecraftSimError, RuntimeError):
    """The solver cannot continue (no convergence after step reduction, non-finite state,
    a bound exceeded); ``t`` is the simulated time reached."""

    def __init__(self, message: str, t: float):
        super().__init__(message, t)
        self.t = t

    def __str__(self) -> str:
        return str(self.args[0])


class BagError(SpacecraftSimError):
    """A problem writing, reading or recovering a bag."""


class JobError(SpacecraftSimError):
    """A job of several processes (the main job) could not run: a node exited, did not come
    up, or reported a solver failure."""
