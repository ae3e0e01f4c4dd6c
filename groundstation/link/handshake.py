"""The handshake of SPEC §6 and its three distinct failures.

The reader thread offers every DEVICE_INFO and every version-error frame carrying id 0x02 to a
:class:`HandshakeWaiter`; :func:`run_handshake` sends HELLO every 250 ms for a time budget
(10 s of host time), and turns what came back into a :class:`DeviceInfo` or the matching error:

* nothing came back: :class:`NoAnswer` (naming the port, whether any bytes or frames came, and
  whether the device runs slower than real time);
* a DEVICE_INFO in a frame of another major version, or announcing another major version:
  :class:`VersionMismatch` (the frozen payload names the device's firmware and version);
* another schema hash at the same minor version: :class:`SchemaMismatch`; at another minor
  version only a warning (the peer may have a newer, compatible table).
"""

from __future__ import annotations

import threading
import time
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
from protocol.versions import MINORS, schema_hash_at

HELLO_INTERVAL_S = 0.25
HELLO_BUDGET_S = 10.0
"""How long HELLO is repeated (SPEC §6 step 3): a budget, not a small count. At 1 % byte loss a
60-byte DEVICE_INFO gets through about half the time; 40 tries fail about once in 10^12."""
HELLO_ATTEMPTS: int | None = None  # no cap on the count: the budget decides
HOST_NAME = "groundstation"
_POLL_S = 0.02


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
            info: DeviceInfo | None = decode_payload(DeviceInfo.MSG_ID, err.payload)  # type: ignore[assignment]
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
        if info.proto_minor in MINORS and info.schema_hash == schema_hash_at(
                info.proto_minor):
            # SPEC §5: an older minor whose hash is our table cut to its version
            warnings.append(f"device speaks protocol {info.proto_major}.{info.proto_minor} "
                            f"(table 0x{info.schema_hash:08X}, the {info.proto_major}."
                            f"{info.proto_minor} part of ours): what "
                            f"{PROTOCOL_MAJOR}.{PROTOCOL_MINOR} added is not used")
            return warnings
        warnings.append(f"device message table 0x{info.schema_hash:08X} (protocol "
                        f"{info.proto_major}.{info.proto_minor}) differs from ours "
                        f"0x{SCHEMA_HASH:08X} ({PROTOCOL_MAJOR}.{PROTOCOL_MINOR}): newer "
                        "fields are ignored")
    return warnings


class _DeviceRate:
    """How fast the device clock seen advances against ours, to tell a device slower than real
    time from one that does not answer (issue 13.14)."""

    def __init__(self, device_ms: Callable[[], int | None], clock: Callable[[], float]) -> None:
        self._device_ms = device_ms
        self._clock = clock
        self._first: tuple[float, int] | None = None
        self._last: tuple[float, int] | None = None

    def sample(self) -> None:
        dev = self._device_ms()
        if dev is None:
            return
        now = self._clock()
        if self._first is None:
            self._first = (now, dev)
        elif self._last is None or self._last[1] != dev:
            self._last = (now, dev)

    def rate(self) -> float | None:
        """Device seconds per host second between the first and latest device times seen."""
        if self._first is None or self._last is None:
            return None
        (w0, d0), (w1, d1) = self._first, self._last
        advanced = ((d1 - d0) & 0xFFFFFFFF) / 1e3
        return None if w1 - w0 < 0.5 or advanced > 0x7FFFFFFF / 1e3 else advanced / (w1 - w0)


def run_handshake(port: str, send: Callable[[Message, int], object], waiter: HandshakeWaiter,
                  progress: Callable[[], tuple[int, int]], *,
                  attempts: int | None = HELLO_ATTEMPTS, interval: float = HELLO_INTERVAL_S,
                  budget_s: float = HELLO_BUDGET_S, host_name: str = HOST_NAME,
                  device_ms: Callable[[], int | None] = lambda: None,
                  clock: Callable[[], float] = time.monotonic) -> tuple[DeviceInfo, list[str]]:
    """Send HELLO until answered; return the DEVICE_INFO and any warnings.

    HELLO goes every ``interval`` of host time until ``budget_s`` has passed (and at most
    ``attempts`` times, if given). Host time, not device time (SPEC §6 step 3): an accelerated
    device waits at t = 0 for our first valid frame, so its clock cannot pace our HELLOs.
    ``device_ms()`` is the latest device time seen (None before any): if the device clock
    advanced far slower than ours, :class:`NoAnswer` says the device runs slower than real
    time. ``progress()`` gives (bytes, valid frames) received so far, to tell a silent port
    from one that talks but never answers.
    """
    waiter.reset()
    rate = _DeviceRate(device_ms, clock)
    t0 = clock()
    sends = 0
    while True:
        send(hello(host_name), 0)
        sends += 1
        due = clock() + interval
        while True:
            answer = waiter.wait(max(0.0, min(_POLL_S, due - clock())))
            if answer is not None:
                warnings = check_answer(port, answer)
                assert answer.info is not None
                return answer.info, warnings
            rate.sample()
            if clock() >= due:
                break
        if clock() - t0 >= budget_s or (attempts is not None and sends >= attempts):
            break
    nbytes, frames = progress()
    raise NoAnswer(port, sends, nbytes, frames, device_rate=rate.rate(),
                   frames_per_s=frames / max(clock() - t0, 1e-3))
