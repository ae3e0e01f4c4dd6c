"""Typed errors of the emulator runtime (clock, UART model, link faults, ports, server)."""

from __future__ import annotations

from firmware_emulator.errors import ConfigError, EmulatorError


class EmulatorRuntimeError(EmulatorError):
    """Base of every error the runtime raises."""


class RuntimeConfigError(EmulatorRuntimeError, ConfigError):
    """An option is out of range or inconsistent (bad baud, probability > 1, ...)."""


class ServePortError(EmulatorRuntimeError, OSError):
    """The serving port (pty or TCP socket) could not be opened or failed."""


class PortClosed(ServePortError):
    """The peer on the port went away (a TCP client disconnected)."""


class ServerStateError(EmulatorRuntimeError):
    """The server was used in the wrong state (started twice, stopped before start...)."""
