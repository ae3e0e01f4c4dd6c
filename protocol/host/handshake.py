"""The handshake of SPEC §6 and its three distinct failures, as a state machine without I/O.

:class:`Handshake` is driven by the host session: it says when a HELLO is due (now, then every
250 ms of host time for a budget of 10 s), takes every DEVICE_INFO and every version-error frame
carrying id 0x02, and turns what came back into a :class:`DeviceInfo` or the matching error:

* nothing came back: :class:`NoAnswer` (naming the port, whether any bytes or frames came, and
  whether the device runs slower than real time);
* a DEVICE_INFO in a frame of another major version, or announcing another major version:
  :class:`VersionMismatch` (the frozen payload names the device's firmware and version);
* another schema hash at the same minor version: :class:`SchemaMismatch`; at another minor
  version only a warning (the peer may have a newer, compatible table).
"""

from __future__ import annotations

from dataclasses import dataclass

from protocol import (
    PROTOCOL_MAJOR,
    PROTOCOL_MINOR,
    SCHEMA_HASH,
    DeviceInfo,
    Hello,
    ProtocolError,
    VersionError,
    decode_payload,
    u32_after,
    u32_diff,
)
from protocol.host.errors import HOST_ERRORS, ErrorTypes, NoAnswer
from protocol.timing import HELLO_BUDGET_MS, HELLO_INTERVAL_MS
from protocol.versions import MINORS, schema_hash_at

HELLO_INTERVAL_S = HELLO_INTERVAL_MS / 1000
HELLO_BUDGET_S = HELLO_BUDGET_MS / 1000
"""How long HELLO is repeated (SPEC §6 step 3): a budget, not a small count. At 1 % byte loss a
60-byte DEVICE_INFO gets through about half the time; 40 tries fail about once in 10^12."""
HELLO_ATTEMPTS: int | None = None  # no cap on the count: the budget decides
HOST_NAME = "host"
"""HELLO's host_name unless the client names itself (the ground station does)."""


@dataclass(frozen=True)
class HandshakeAnswer:
    """What came back to a HELLO: a DEVICE_INFO, and the frame's major version."""

    info: DeviceInfo | None
    frame_version: int


def answer_of_version_error(err: VersionError) -> HandshakeAnswer | None:
    """The answer a version-error frame carries, if it is a DEVICE_INFO (SPEC §6 step 3)."""
    if err.msg_id != DeviceInfo.MSG_ID:
        return None
    try:
        info: DeviceInfo | None = decode_payload(DeviceInfo.MSG_ID, err.payload)
    except ProtocolError:  # pragma: no cover - the frozen layout always decodes
        info = None
    return HandshakeAnswer(info, err.version)


def hello(host_name: str = HOST_NAME) -> Hello:
    return Hello(proto_major=PROTOCOL_MAJOR, proto_minor=PROTOCOL_MINOR,
                 schema_hash=SCHEMA_HASH, host_name=host_name[:16])


def check_answer(port: str, answer: HandshakeAnswer,
                 errors: ErrorTypes = HOST_ERRORS) -> list[str]:
    """Raise the matching :class:`HandshakeError`, or return warnings for a usable device."""
    info = answer.info
    if answer.frame_version != PROTOCOL_MAJOR:
        raise errors.version_mismatch(port, answer.frame_version, PROTOCOL_MAJOR, info)
    assert info is not None
    if info.proto_major != PROTOCOL_MAJOR:
        raise errors.version_mismatch(port, info.proto_major, PROTOCOL_MAJOR, info)
    warnings: list[str] = []
    if info.schema_hash != SCHEMA_HASH:
        if info.proto_minor == PROTOCOL_MINOR:
            raise errors.schema_mismatch(port, info.schema_hash, SCHEMA_HASH, info)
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

    def __init__(self) -> None:
        self._first: tuple[float, int] | None = None
        self._last: tuple[float, int] | None = None

    def sample(self, now: float, dev: int | None) -> None:
        if dev is None:
            return
        if self._first is None:
            self._first = (now, dev)
        elif self._last is None or self._last[1] != dev:
            self._last = (now, dev)

    def rate(self) -> float | None:
        """Device seconds per host second between the first and latest device times seen."""
        if self._first is None or self._last is None:
            return None
        (w0, d0), (w1, d1) = self._first, self._last
        if w1 - w0 < 0.5 or not u32_after(d1, d0):
            return None
        return u32_diff(d1, d0) / 1e3 / (w1 - w0)


class Handshake:
    """One run of SPEC §6 step 3: HELLO at once and every ``interval`` s of host time until an
    answer, for ``budget_s`` s (and at most ``attempts`` HELLOs, if given).

    Host time, not device time: an accelerated device waits at t = 0 for our first valid frame,
    so its clock cannot pace our HELLOs. :meth:`due` says whether to send a HELLO now;
    :meth:`answered` checks an answer (raising the matching :class:`HandshakeError`);
    :meth:`expired` builds the :class:`NoAnswer` once the budget is spent.
    """

    def __init__(self, port: str, now: float, *, attempts: int | None = HELLO_ATTEMPTS,
                 interval: float = HELLO_INTERVAL_S, budget_s: float = HELLO_BUDGET_S,
                 host_name: str = HOST_NAME, errors: ErrorTypes = HOST_ERRORS) -> None:
        self.port = port
        self.attempts = attempts
        self.interval = interval
        self.budget_s = budget_s
        self.hello = hello(host_name)
        self.sends = 0
        self._t0 = now
        self._next = now
        self._rate = _DeviceRate()
        self.errors = errors  # the classes it raises (a client's subclasses of ours)

    def due(self, now: float, device_ms: int | None) -> bool:
        """Whether a HELLO goes now (counted as sent). ``device_ms``: the latest device time
        seen, if any, to say in a :class:`NoAnswer` that the device runs slow."""
        self._rate.sample(now, device_ms)
        if now < self._next or self.out_of_budget(now):
            return False
        self.sends += 1
        self._next = now + self.interval
        return True

    def out_of_budget(self, now: float) -> bool:
        """The last HELLO's interval has passed and the budget (or the count) is spent."""
        if self.sends == 0 or now < self._next:
            return False
        return now - self._t0 >= self.budget_s or (
            self.attempts is not None and self.sends >= self.attempts)

    def expired(self, now: float, nbytes: int, frames: int) -> NoAnswer:
        """The error of a handshake that got no answer, given what was received meanwhile."""
        return self.errors.no_answer(self.port, self.sends, nbytes, frames,
                                     device_rate=self._rate.rate(),
                                     frames_per_s=frames / max(now - self._t0, 1e-3))

    def answered(self, answer: HandshakeAnswer) -> tuple[DeviceInfo, list[str]]:
        """The DEVICE_INFO and any warnings, or the matching :class:`HandshakeError`."""
        warnings = check_answer(self.port, answer, self.errors)
        assert answer.info is not None
        return answer.info, warnings
