"""The host side of the protocol, without I/O: :class:`HostSession` and its parts.

``session`` (bytes in, events and an outbox out), ``commands`` (request ids, retries, final
ACKs: SPEC §8), ``heartbeat`` (§7), ``handshake`` (§6), ``stats`` (the link's counters) and
``errors`` (what a session raises). See :mod:`protocol.host.session` for why this is here.

Typical use (a client supplies the I/O and the time)::

    session = HostSession(port="sim", now=t)
    session.start_handshake(t)
    write(session.data_to_send())
    for event in session.feed(read(), t): ...
    handle = session.submit(CmdStraight(request_id=0, distance_mm=1000, speed_mm_s=400), t)
"""

from protocol.host.commands import CommandHandle, CommandManager, CommandResult, CommandState
from protocol.host.errors import (
    HOST_ERRORS,
    CommandError,
    CommandFailed,
    CommandLost,
    CommandRefused,
    CommandTimeout,
    DeviceRebooted,
    ErrorTypes,
    HandshakeError,
    HostError,
    InvalidCommand,
    LinkClosed,
    NoAnswer,
    SchemaMismatch,
    VersionMismatch,
)
from protocol.host.session import (
    CommandEvent,
    HandshakeDone,
    HandshakeFailed,
    HostSession,
    LinkLost,
    LinkRestored,
    LinkState,
    Outgoing,
    Rebooted,
    SessionEvent,
    SessionOptions,
    StateChanged,
)
from protocol.host.stats import LinkStats, RttSummary

__all__ = [
    "HOST_ERRORS", "CommandError", "CommandEvent", "CommandFailed", "CommandHandle",
    "CommandLost", "CommandManager", "CommandRefused", "CommandResult", "CommandState",
    "CommandTimeout", "DeviceRebooted", "ErrorTypes", "HandshakeDone", "HandshakeError",
    "HandshakeFailed", "HostError", "HostSession", "InvalidCommand", "LinkClosed", "LinkLost",
    "LinkRestored", "LinkState", "LinkStats", "NoAnswer", "Outgoing", "Rebooted",
    "RttSummary", "SchemaMismatch", "SessionEvent", "SessionOptions", "StateChanged",
    "VersionMismatch",
]
