"""Typed errors of the ground station.

Every error the CLI can show derives from :class:`GroundStationError`, so ``main()`` turns any of
them into one line on stderr and exit status 1. Each failure the operator must tell apart (a port
that cannot be opened, a silent device, another protocol version, another message table) has its
own class, following rosserial's lesson that "lost sync" and "version mismatch" must not be
confused.

The link's and the commands' errors are the protocol's host session's
(:mod:`protocol.host.errors`), each subclassed into this tree: :data:`HOST_ERRORS` makes the
ground station's session raise these, which ``except protocol.host.X`` catches too.
"""

from __future__ import annotations

from protocol.host import errors as host


class GroundStationError(Exception):
    """Base of every error the ground station reports."""


# --- link ---------------------------------------------------------------------------------------


class LinkError(GroundStationError):
    """The link to the device failed."""


class PortError(LinkError):
    """A port that does not exist or cannot be opened; names the port and the OS reason."""

    def __init__(self, port: str, reason: str) -> None:
        super().__init__(f"{port}: {reason}")
        self.port = port
        self.reason = reason


class PortInUse(PortError):
    """Another program holds the port's exclusive lock (a second ground station, say)."""

    def __init__(self, port: str, holder: str | None) -> None:
        who = f" by {holder}" if holder else " by another program"
        super().__init__(port, f"in use{who}; close it first (the port is opened exclusively "
                         "so that two stations never command one robot)")
        self.holder = holder


class LinkClosed(LinkError, host.LinkClosed):
    """The link was closed (by us, or the port went away) while something waited on it."""


class EmbeddedEmulatorError(LinkError):
    """The embedded emulator could not be started or died."""


class HandshakeError(LinkError, host.HandshakeError):
    """The handshake of SPEC §6 did not succeed."""

    HOST = "this ground station"


class NoAnswer(HandshakeError, host.NoAnswer):
    """No DEVICE_INFO after the last HELLO: nothing answers on that port."""


class VersionMismatch(HandshakeError, host.VersionMismatch):
    """The device speaks another protocol major version (read from the frozen DEVICE_INFO)."""


class SchemaMismatch(HandshakeError, host.SchemaMismatch):
    """Same major version, but another message table (schema hash) at the same minor version."""


class DeviceRebooted(LinkError, host.DeviceRebooted):
    """The device's clock went backwards: it rebooted and forgot every running command."""


# --- commands -----------------------------------------------------------------------------------


class CommandError(GroundStationError, host.CommandError):
    """A command did not complete."""


class InvalidCommand(CommandError, host.InvalidCommand):
    """A command field is outside the range of the message table; it was not sent."""


class CommandTimeout(CommandError, host.CommandTimeout):
    """No ACK after the last retransmission (SPEC §8: 250 ms, 3 retries)."""


class CommandLost(CommandTimeout, host.CommandLost):
    """A long command was accepted, then nothing was heard of it for 3 s (SPEC §8)."""


class CommandRefused(CommandError, host.CommandRefused):
    """The device refused the command; ``field`` names the offending field for INVALID_ARGUMENT."""


class CommandFailed(CommandError, host.CommandFailed):
    """The device ran the command but it ended early (ABORTED_*) or FAILED."""


class ParamError(CommandError):
    """A parameter name or value the device does not know or accept."""


# --- recording ----------------------------------------------------------------------------------


class RecordingError(GroundStationError):
    """An MCAP recording cannot be written, read or recovered."""


class ReplayError(RecordingError):
    """A recording cannot be replayed (no frames, bad time range...)."""


HOST_ERRORS = host.ErrorTypes(
    no_answer=NoAnswer, version_mismatch=VersionMismatch, schema_mismatch=SchemaMismatch,
    device_rebooted=DeviceRebooted, invalid_command=InvalidCommand,
    command_timeout=CommandTimeout, command_lost=CommandLost, command_refused=CommandRefused,
    command_failed=CommandFailed)
"""What the ground station's host session raises: the protocol session's errors, as members
of this tree (so ``main()`` reports each as one line)."""
