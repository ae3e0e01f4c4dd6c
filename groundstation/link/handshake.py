"""The handshake of SPEC §6 and its three distinct failures.

The reader thread offers every DEVICE_INFO and every version-error frame carrying id 0x02 to a
:class:`HandshakeWaiter`; :func:`run_handshake` sends HELLO up to four times, 250 ms apart, and
turns what came back into a :class:`DeviceInfo` or the matching error:

* nothing came back: :class:`NoAnswer` (naming the port, and whether any bytes or frames came);
* a DEVICE_INFO in a frame of another major version, or announcing another major version:
  :class:`VersionMismatch` (the frozen payload names the device's firmware and version);
* another schema hash at the same minor version: :class:`SchemaMismatch`; at another minor
  version only a warning (the peer may have a newer, compatible table).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

from groundstation.errors import NoAnswer, SchemaMismatch, VersionMismatch
from protocol import (
    PROTOCOL_MAJOR,
    PROTOCOL_MINOR,
    SCHEMA_HASH,
    DeviceInfo,
    Hello,
    Message,
    ProtocolError,
    VersionError,
    decode_payload,
)

HELLO_INTERVAL_S = 0.25
HELLO_ATTEMPTS = 4
HOST_NAME = "groundstation"


@dataclass(frozen=True)
class HandshakeAnswer:
    """What came back to a HELLO: a DEVICE_INFO, and the frame's major version."""

    info: DeviceInfo | None
    frame_version: int


class HandshakeWaiter:
    """A one-slot mailbox filled by the reader thread."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self._answer: HandshakeAnswer | None = None

    def reset(self) -> None:
        self._answer = None
        self._event.clear()

    def offer_info(self, info: DeviceInfo) -> None:
        self._answer = HandshakeAnswer(info, PROTOCOL_MAJOR)
        self._event.set()

    def offer_version_error(self, err: VersionError) -> None:
        if err.msg_id != DeviceInfo.MSG_ID:
            return
        try:
            info: DeviceInfo | None = decode_payload(DeviceInfo.MSG_ID, err.payload)
        except ProtocolError:  # pragma: no cover - the frozen layout always decodes
            info = None
        self._answer = HandshakeAnswer(info, err.version)
        self._event.set()

    def wait(self, timeout: float) -> HandshakeAnswer | None:
        if self._event.wait(timeout):
            return self._answer
        return None


def hello(host_name: str = HOST_NAME) -> Hello:
    return Hello(proto_major=PROTOCOL_MAJOR, proto_minor=PROTOCOL_MINOR,
                 schema_hash=SCHEMA_HASH, host_name=host_name[:16])


def check_answer(port: str, answer: HandshakeAnswer) -> list[str]:
    """Raise the matching :class:`HandshakeError`, or return warnings for a usable device."""
    info = answer.info
    if answer.frame_version != PROTOCOL_MAJOR:
        raise VersionMismatch(port, answer.frame_version, PROTOCOL_MAJOR, info)
    assert info is not None
    if info.proto_major != PROTOCOL_MAJOR:
        raise VersionMismatch(port, info.proto_major, PROTOCOL_MAJOR, info)
    warnings: list[str] = []
    if info.schema_hash != SCHEMA_HASH:
        if info.proto_minor == PROTOCOL_MINOR:
            raise SchemaMismatch(port, info.schema_hash, SCHEMA_HASH, info)
        warnings.append(f"device message table 0x{info.schema_hash:08X} (protocol "
                        f"{info.proto_major}.{info.proto_minor}) differs from ours "
                        f"0x{SCHEMA_HASH:08X} ({PROTOCOL_MAJOR}.{PROTOCOL_MINOR}): newer "
                        "fields are ignored")
    return warnings


def run_handshake(port: str, send: Callable[[Message, int], object], waiter: HandshakeWaiter,
                  progress: Callable[[], tuple[int, int]], *,
                  attempts: int = HELLO_ATTEMPTS, interval: float = HELLO_INTERVAL_S,
                  host_name: str = HOST_NAME) -> tuple[DeviceInfo, list[str]]:
    """Send HELLO until answered; return the DEVICE_INFO and any warnings.

    ``progress()`` gives (bytes, valid frames) received so far, to tell a silent port from one
    that talks but never answers.
    """
    waiter.reset()
    for _ in range(attempts):
        send(hello(host_name), 0)
        answer = waiter.wait(interval)
        if answer is not None:
            warnings = check_answer(port, answer)
            assert answer.info is not None
            return answer.info, warnings
    nbytes, frames = progress()
    raise NoAnswer(port, attempts, nbytes, frames)
