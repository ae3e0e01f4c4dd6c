"""Typed errors of the host session: a handshake that failed, a command that did not complete.

They derive from :class:`~protocol.errors.ProtocolError` through :class:`HostError`. A client
with an exception tree of its own (the ground station's ``GroundStationError``) subclasses
each of them in that tree and hands the session an :class:`ErrorTypes` naming its classes: the
session then raises the client's classes, which are still these (``except
protocol.host.CommandTimeout`` catches the ground station's too).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from protocol.enums import ResultCode
from protocol.errors import ProtocolError

if TYPE_CHECKING:  # pragma: no cover
    from protocol.messages import Ack, DeviceInfo


class HostError(ProtocolError):
    """Base of the errors a host session reports."""

    kind = "host"


class LinkClosed(HostError):
    """The link was closed (by us, or the port went away) while something waited on it."""


class HandshakeError(HostError):
    """The handshake of SPEC §6 did not succeed."""

    HOST = "this host"
    """How the messages name our side (the ground station says "this ground station")."""


class NoAnswer(HandshakeError):
    """No DEVICE_INFO after the last HELLO: nothing answers on that port."""

    def __init__(self, port: str, attempts: int, bytes_seen: int, frames_seen: int, *,
                 device_rate: float | None = None, frames_per_s: float | None = None) -> None:
        if bytes_seen == 0:
            why = "nothing received"
        elif frames_seen == 0:
            why = f"{bytes_seen} bytes received but no valid frame (wrong baud rate or device?)"
        else:
            why = f"{frames_seen} valid frames received but no DEVICE_INFO"
        if device_rate is not None and device_rate < 0.5:
            why += (f"; the device runs slower than real time (its clock advanced "
                    f"{device_rate:.3g} s per second): a slow emulator needs a longer wait")
        elif frames_seen and frames_per_s is not None and frames_per_s < 2:
            why += (f"; only {frames_per_s:.2g} frames/s arrive, where a device at real time "
                    "sends at least 10 HEARTBEATs/s: it may run slower than real time")
        super().__init__(f"{port}: no answer to {attempts} HELLOs ({why})")
        self.device_rate = device_rate
        self.port = port
        self.attempts = attempts
        self.bytes_seen = bytes_seen
        self.frames_seen = frames_seen


def _device_name(info: DeviceInfo) -> str:
    name = info.firmware_name or "device"
    return f"{name} {info.fw_major}.{info.fw_minor}.{info.fw_patch}"


class _Mismatch(HandshakeError):
    """A device that answered, with something we cannot use (``ours``: what we have)."""

    def __init__(self, text: str, port: str, ours: int, info: DeviceInfo | None) -> None:
        super().__init__(f"{port}: {text}")
        self.port = port
        self.ours = ours
        self.info = info


class VersionMismatch(_Mismatch):
    """The device speaks another protocol major version (read from the frozen DEVICE_INFO)."""

    def __init__(self, port: str, device_major: int, ours: int, info: DeviceInfo | None) -> None:
        who = _device_name(info) if info is not None else "the device"
        super().__init__(f"protocol version mismatch: {who} speaks protocol {device_major}.x, "
                         f"{self.HOST} speaks {ours}.x", port, ours, info)
        self.device_major = device_major


class SchemaMismatch(_Mismatch):
    """Same major version, but another message table (schema hash) at the same minor version."""

    info: DeviceInfo

    def __init__(self, port: str, device_hash: int, ours: int, info: DeviceInfo) -> None:
        super().__init__(f"schema mismatch: {_device_name(info)} has message table "
                         f"0x{device_hash:08X} (protocol {info.proto_major}.{info.proto_minor}), "
                         f"{self.HOST} 0x{ours:08X}", port, ours, info)
        self.device_hash = device_hash


class DeviceRebooted(HostError):
    """The device's clock went backwards: it rebooted and forgot every running command."""


class CommandError(HostError):
    """A command did not complete."""


class InvalidCommand(CommandError, ValueError):
    """A command field is outside the range of the message table; it was not sent."""

    def __init__(self, command: str, field: str, value: object, message: str) -> None:
        super().__init__(f"{command}: {message}")
        self.command = command
        self.field = field
        self.value = value


class CommandTimeout(CommandError):
    """No ACK after the last retransmission (SPEC §8: 250 ms, 3 retries)."""

    def __init__(self, command: str, request_id: int, sends: int,
                 text: str | None = None) -> None:
        super().__init__(text or f"{command} (request {request_id}): no ACK after {sends} sends")
        self.command = command
        self.request_id = request_id
        self.sends = sends


class CommandLost(CommandTimeout):
    """A long command was accepted, then nothing was heard of it for 3 s (SPEC §8)."""

    def __init__(self, command: str, request_id: int, sends: int, silent_s: float) -> None:
        super().__init__(command, request_id, sends, f"{command} (request {request_id}): "
                         f"accepted, then no progress for {silent_s:.1f} s")


class CommandRefused(CommandError):
    """The device refused the command; ``field`` names the offending field for INVALID_ARGUMENT."""

    def __init__(self, command: str, request_id: int, result: ResultCode,
                 field: str | None, detail: int) -> None:
        text = f"{command} refused: {result.name}"
        if field is not None:
            text += f" (field {field}, limit {detail})"
        super().__init__(text)
        self.command = command
        self.request_id = request_id
        self.result = result
        self.field = field
        self.detail = detail


class CommandFailed(CommandError):
    """The device ran the command but it ended early (ABORTED_*) or FAILED."""

    def __init__(self, command: str, ack: Ack) -> None:
        super().__init__(f"{command}: {ResultCode(ack.result).name}")
        self.command = command
        self.ack = ack
        self.result = ResultCode(ack.result)


@dataclass(frozen=True)
class ErrorTypes:
    """The classes a session raises: these, or a client's subclasses of them."""

    no_answer: type[NoAnswer] = NoAnswer
    version_mismatch: type[VersionMismatch] = VersionMismatch
    schema_mismatch: type[SchemaMismatch] = SchemaMismatch
    device_rebooted: type[DeviceRebooted] = DeviceRebooted
    invalid_command: type[InvalidCommand] = InvalidCommand
    command_timeout: type[CommandTimeout] = CommandTimeout
    command_lost: type[CommandLost] = CommandLost
    command_refused: type[CommandRefused] = CommandRefused
    command_failed: type[CommandFailed] = CommandFailed


HOST_ERRORS = ErrorTypes()
"""The protocol package's own classes (a client without an exception tree of its own)."""
