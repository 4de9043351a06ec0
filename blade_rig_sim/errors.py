"""Every exception the package raises on purpose, in one place.

Every error a user can cause (a bad parameter, a bad command line, a damaged file, a refused
peer input) is one of these, so that the front ends (``blade-rig``, the ROS processes) can print
one clear line and exit with status 2 instead of a traceback.
"""

from __future__ import annotations

__all__ = ["BagError", "BladeRigError", "ConfigError", "InputError"]


class BladeRigError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(BladeRigError, ValueError):
    """A parameter is unknown, of the wrong type, non-finite or out of its allowed range.

    Parameters
    ----------
    key : str
        The parameter.
    problem : str
        What is wrong with it, in words.
    """

    def __init__(self, key: str, problem: str) -> None:
        super().__init__(f"parameter '{key}': {problem}")
        self.key = key
        self.problem = problem


class InputError(BladeRigError, ValueError):
    """A run-time input (a command, an initial state, an array, an option) is malformed."""


class BagError(BladeRigError):
    """A bag is missing, not a bag, damaged or of no use for the asked operation."""
