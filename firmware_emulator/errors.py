"""Typed exceptions of the firmware_emulator package.

Everything the package raises on purpose derives from :class:`EmulatorError`, so a caller can
catch the package's failures without catching programming errors.
"""

from __future__ import annotations


class EmulatorError(Exception):
    """Base of every error the emulator package raises on purpose."""


class ConfigError(EmulatorError, ValueError):
    """An emulator configuration (or command-line option) is invalid."""


class DeviceError(EmulatorError):
    """The Device API was used wrongly (e.g. a message-mode call on a wire-mode device)."""


class FirmwareError(EmulatorError):
    """The native (C) firmware failed inside one of its board callbacks (a bug, not bad input)."""


class SimulationError(EmulatorError):
    """A ``simulate`` run could not produce its result (e.g. the move never finished)."""
