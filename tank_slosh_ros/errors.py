"""Exceptions of tank_slosh_ros: each says what is wrong in one line, naming the culprit."""

from __future__ import annotations

__all__ = ['ConfigError', 'NotIdentifiableError', 'TankSloshError']


class TankSloshError(Exception):
    """Base class of the package's own errors."""


class ConfigError(TankSloshError, ValueError):
    """A configuration file or parameter is missing, unknown, mistyped or out of range."""


class NotIdentifiableError(TankSloshError, ValueError):
    """The drives do not hold what a calibration estimate needs (the message says what)."""
