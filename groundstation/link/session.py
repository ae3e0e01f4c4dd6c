"""The ground station's host session: :class:`protocol.host.HostSession` with its errors.

The session (bytes in, events and an outbox out: handshake, heartbeats, commands, device
clock, reboot and lost-link detection) is the protocol's, shared with the emulator's in-process
host. What is the ground station's is its name in HELLO and its exception tree: here the
session raises :mod:`groundstation.errors`' classes, so the CLI and the UI report them as
ground-station errors (each is also the protocol's class of the same name).
"""

from __future__ import annotations

from typing import ClassVar

from groundstation.errors import HOST_ERRORS
from protocol.host import session as _host
from protocol.host.errors import ErrorTypes
from protocol.host.session import SessionOptions

HOST_NAME = "groundstation"
OPTIONS = SessionOptions(host_name=HOST_NAME)
"""The ground station's defaults: the SPEC's figures, and its name in HELLO."""


class HostSession(_host.HostSession):
    """The protocol's host session, raising the ground station's errors."""

    errors: ClassVar[ErrorTypes] = HOST_ERRORS
    default_options: ClassVar[SessionOptions] = OPTIONS


__all__ = ["HOST_NAME", "OPTIONS", "HostSession"]
