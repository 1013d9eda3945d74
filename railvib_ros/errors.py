"""Exceptions raised by the railvib_ros core."""
from __future__ import annotations

__all__ = ['BandError', 'ConfigError', 'ConvergenceError', 'InputFileError', 'ParameterRangeError',
           'RailvibError', 'SimulatorStateError']


class RailvibError(Exception):
    """Base class of every error the package raises on purpose."""


class ConfigError(RailvibError):
    """A configuration file or value is invalid; the message is one line naming file and key."""


class ParameterRangeError(RailvibError, ValueError):
    """A model or synthesis parameter lies outside its valid range."""


class BandError(ParameterRangeError):
    """A requested excitation band is empty, inverted or above the Nyquist frequency."""


class InputFileError(RailvibError):
    """A data file given to a command (CSV, bag) is missing, malformed or non-finite."""


class SimulatorStateError(RailvibError, RuntimeError):
    """A simulator call that its state does not allow (a start after the first push)."""


class ConvergenceError(RailvibError, RuntimeError):
    """A nonlinear solve (Newton on the Hertz contact) did not converge."""
