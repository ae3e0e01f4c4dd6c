"""Frames: header + payload + CRC, COBS-encoded and ended by a 0x00 delimiter (SPEC.md §Frame).

:class:`FrameEncoder` numbers outgoing frames; :class:`StreamDecoder` takes chunks of any size and
returns decoded :class:`Frame` objects and typed errors, resynchronising at every delimiter.
"""

from __future__ import annotations

import os
import struct
import warnings
from binascii import crc_hqx
from collections.abc import Callable
from dataclasses import dataclass, fields
from types import ModuleType
from typing import NamedTuple

from cobs import cobs

from protocol.codec import FAST_BY_CLASS, FAST_BY_ID, UNPACKERS, FastPath, encode_payload
from protocol.constants import (
    CRC_INIT,
    MAX_ENCODED,
    MAX_PAYLOAD,
    MAX_RAW,
    MIN_RAW,
    PROTOCOL_MAJOR,
)
from protocol.enums import FrameFlags
from protocol.errors import (
    CrcError,
    EncodeError,
    FrameError,
    FramingError,
    LengthError,
    UnknownMessageError,
    VersionError,
)
from protocol.schema import REGISTRY, Message

_HEADER = struct.Struct("<BBBBB")
_SIM = int(FrameFlags.SIM)


class Frame(NamedTuple):
    """A decoded frame: the message and the header fields that travelled with it."""

    msg: Message
    seq: int
    flags: int
    encoded: bytes  # the COBS bytes as received, without the delimiter


_pack_crc = struct.Struct("<H").pack
_cobs_encode = cobs.encode
_cobs_decode = cobs.decode
_new = tuple.__new__


def seal(body: bytes) -> bytes:
    """Header + payload -> wire bytes: the CRC appended, COBS-stuffed, the delimiter added."""
    return _cobs_encode(body + _pack_crc(crc_hqx(body, CRC_INIT))) + b"\x00"


def encode_raw_frame(version: int, msg_id: int, seq: int, flags: int, payload: bytes, *,
                     length: int | None = None, crc_xor: int = 0) -> bytes:
    """A frame built field by field, valid or deliberately not (a wrong version, length or
    CRC with ``crc_xor``), for test vectors, conformance checks and fuzzing."""
    body = _HEADER.pack(version, msg_id, seq, flags,
                        len(payload) if length is None else length) + payload
    return _cobs_encode(body + _pack_crc(crc_hqx(body, CRC_INIT) ^ crc_xor)) + b"\x00"


def _headers(fast: FastPath) -> tuple[bytes, ...]:
    """The 256 possible headers of a message sent with ``flags`` 0, indexed by ``seq``."""
    return tuple(bytes((PROTOCOL_MAJOR, fast.msg_id, seq, fast.sim, fast.size))
                 for seq in range(256))


#: message class -> (headers by seq, payload packer), for numeric messages sent with flags 0:
#: the hot path of both encoders then packs only the payload and prepends a ready header.
_FRAME_PARTS: dict[type[Message], tuple[tuple[bytes, ...], Callable[..., bytes]]] = {
    cls: (_headers(fast), fast.pack) for cls, fast in FAST_BY_CLASS.items()
}


def encode_frame(msg: Message, seq: int = 0, flags: int = 0, *,
                 version: int = PROTOCOL_MAJOR) -> bytes:
    """The complete wire bytes of one frame, delimiter included."""
    if _cframe is not None and version == PROTOCOL_MAJOR:
        data = _cframe.encode(msg, seq, flags)
        if data is not None:
            return data  # (None: a case only the Python path below takes or reports)
    parts = _FRAME_PARTS.get(type(msg))
    if parts is not None and not flags and version == PROTOCOL_MAJOR:
        try:
            if 0 <= seq <= 0xFF:
                # msg[:] is a plain tuple: *-unpacking the tuple subclass itself would copy it
                # through the generic iterator, which costs more than the slice.
                body = parts[0][seq] + parts[1](*msg[:])
                return _cobs_encode(body + _pack_crc(crc_hqx(body, CRC_INIT))) + b"\x00"
        except (struct.error, TypeError):
            pass  # a value that does not fit: the general path raises the EncodeError
    return _encode_general(msg, seq, flags, version)


def _encode_general(msg: Message, seq: int, flags: int, version: int) -> bytes:
    """Any message, flags and version; raises :class:`EncodeError` for values that do not fit."""
    fast = FAST_BY_CLASS.get(type(msg))
    if fast is not None and version == PROTOCOL_MAJOR:
        try:
            body = fast.pack_frame(PROTOCOL_MAJOR, fast.msg_id, seq, flags | fast.sim, fast.size,
                                   *msg)
        except (struct.error, TypeError) as exc:
            raise EncodeError(f"{msg.DEF.name}: {exc}") from None
        return seal(body)
    payload = encode_payload(msg)
    if len(payload) > MAX_PAYLOAD:  # pragma: no cover - the table test forbids it
        raise EncodeError(f"{msg.DEF.name}: payload of {len(payload)} bytes")
    if msg.DEF.sim_only:
        flags |= _SIM
    try:
        body = _HEADER.pack(version, msg.MSG_ID, seq, flags, len(payload)) + payload
    except struct.error as exc:
        raise EncodeError(f"header: {exc}") from None
    return seal(body)


def decode_frame(encoded: bytes) -> Frame:
    """Decode the bytes between two delimiters; raises a :class:`FrameError` subclass."""
    if len(encoded) > MAX_ENCODED:
        raise LengthError(f"oversized frame: {len(encoded)} bytes > {MAX_ENCODED}", raw=encoded)
    try:
        raw = _cobs_decode(encoded)
    except cobs.DecodeError as exc:
        raise FramingError(f"bad COBS: {exc}", raw=encoded) from None
    n = len(raw)
    if n < MIN_RAW:
        raise LengthError(f"runt frame: {n} bytes < {MIN_RAW}", raw=encoded)
    if crc_hqx(raw[:-2], CRC_INIT) != raw[-2] | (raw[-1] << 8):
        raise CrcError("CRC mismatch", raw=encoded)
    version = raw[0]
    msg_id = raw[1]
    if version != PROTOCOL_MAJOR:
        raise VersionError(f"protocol major version {version}, expected {PROTOCOL_MAJOR}",
                           version=version, msg_id=msg_id, payload=raw[5:-2], raw=encoded)
    length = raw[4]
    if length != n - MIN_RAW:
        raise LengthError(f"length field {length} but {n - MIN_RAW} payload bytes", raw=encoded)
    fast = FAST_BY_ID.get(msg_id)
    if fast is not None and length == fast.size:
        return _new(Frame, (_new(fast.cls, fast.unpack_from(raw, 5)), raw[2], raw[3], encoded))
    entry = UNPACKERS.get(msg_id)
    if entry is None:
        raise UnknownMessageError(f"unknown message id 0x{msg_id:02X}", msg_id=msg_id,
                                  raw=encoded, seq=raw[2])
    unpack, size = entry
    payload = raw[5:-2]
    if length != size:
        payload = payload + bytes(size - length) if length < size else payload[:size]
    return Frame(unpack(payload), raw[2], raw[3], encoded)


class PyFrameEncoder:
    """Encodes messages with a sequence number that increments per frame and wraps at 256.

    The pure-Python encoder: :class:`FrameEncoder` is this, or the same in C (protocol._cframe)
    where that module is built; both give the same bytes, counters and errors."""

    def __init__(self, seq: int = 0) -> None:
        self.seq = seq & 0xFF
        self.frames = 0
        self.bytes = 0

    def encode(self, msg: Message, flags: int = 0) -> bytes:
        seq = self.seq
        parts = _FRAME_PARTS.get(type(msg))
        data = None
        if parts is not None and not flags:
            try:
                if 0 <= seq <= 0xFF:  # (only a caller that set .seq itself could break it)
                    body = parts[0][seq] + parts[1](*msg[:])  # as in encode_frame()
                    data = _cobs_encode(body + _pack_crc(crc_hqx(body, CRC_INIT))) + b"\x00"
            except (struct.error, TypeError):
                pass  # the general path below raises the EncodeError
        if data is None:
            data = _encode_general(msg, seq, flags, PROTOCOL_MAJOR)
        self.seq = (seq + 1) & 0xFF
        self.frames += 1
        self.bytes += len(data)
        return data


_COUNTER = {
    CrcError: "crc_errors",
    FramingError: "framing_errors",
    LengthError: "length_errors",
    UnknownMessageError: "unknown_ids",
    VersionError: "version_errors",
}

#: The decoder's counters of bad frames, which every "receive errors" total adds up.
ERROR_COUNTERS: tuple[str, ...] = tuple(_COUNTER.values())


@dataclass
class DecoderStats:
    """What a :class:`StreamDecoder` has seen. ``seq_gaps`` counts frames missing by sequence."""

    bytes: int = 0
    frames: int = 0
    crc_errors: int = 0
    framing_errors: int = 0
    length_errors: int = 0
    unknown_ids: int = 0
    version_errors: int = 0
    seq_gaps: int = 0
    seq_repeats: int = 0

    @property
    def errors(self) -> int:
        return sum(getattr(self, name) for name in ERROR_COUNTERS)

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


#: msg_id -> (class, unpack_from, payload size, decoded frame size) of numeric messages: the
#: decoder's inlined fast path indexes this list with the id byte (cheaper than a dict look-up).
#: Other ids get an entry no decoded frame's size can match (-1), so they take the slow path.
#: So do layouts of MAX_RAW bytes or more: a run longer than MAX_ENCODED (a length error)
#: COBS-decodes to at least MAX_RAW bytes, so it can then never pass the fast path's size check.
_FastEntry = tuple[type[Message] | None, Callable[..., tuple[int, ...]] | None, int, int]
_NOT_FAST: _FastEntry = (None, None, -1, -1)
_FAST_DECODE: list[_FastEntry] = [_NOT_FAST] * 256
for _id, _fast in FAST_BY_ID.items():
    if _fast.size + MIN_RAW < MAX_RAW:
        _FAST_DECODE[_id] = (_fast.cls, _fast.unpack_from, _fast.size, _fast.size + MIN_RAW)


class PyStreamDecoder:
    """Feed it chunks of any size; it returns frames and typed errors in stream order.

    The pure-Python decoder: :class:`StreamDecoder` is this, with its split loop in C
    (protocol._cframe) where that module is built; both return the same frames and errors.

    Memory is bounded: at most :data:`MAX_ENCODED` bytes are held between delimiters; a longer
    run is reported once as a :class:`LengthError` and skipped up to the next delimiter.
    """

    def __init__(self) -> None:
        self._buf = b""
        self._discarding = False  # inside an oversized run, waiting for the next delimiter
        self._last_seq: int | None = None
        self.stats = DecoderStats()

    def reset_sequence(self) -> None:
        """Forget the last sequence number (a new session, or a peer that rebooted)."""
        self._last_seq = None

    def feed(self, data: bytes) -> list[Frame | FrameError]:
        stats = self.stats
        stats.bytes += len(data)
        if self._buf:
            data = self._buf + data
        out: list[Frame | FrameError] = []
        if 0 in data:  # (an int needle: `b"\x00" in data` takes a much slower generic path)
            parts = data.split(b"\x00")
            tail = parts.pop()
            if self._discarding:
                parts.pop(0)  # the end of the oversized run already reported
                self._discarding = False
            # The loop inlines decode_frame() for its common case: a valid frame of a numeric
            # message of exactly this version's size. Anything else (errors, text messages,
            # other sizes) goes through decode_frame() itself, which so decides every other
            # outcome, in SPEC §4's order. Per-frame counters live in locals until the end.
            append = out.append
            last = self._last_seq
            frames = gaps = repeats = 0
            for part in parts:
                if not part:
                    continue  # back-to-back delimiters: idle line or a flush, not an error
                try:
                    raw = _cobs_decode(part)
                except cobs.DecodeError:
                    raw = b""  # decode_frame() reports it
                n = len(raw)
                # (an oversized run never matches an entry's size: see _FAST_DECODE)
                entry = _FAST_DECODE[raw[1]] if n >= MIN_RAW else _NOT_FAST
                if (n == entry[3] and raw[4] == entry[2] and raw[0] == PROTOCOL_MAJOR
                        and crc_hqx(raw[:-2], CRC_INIT) == raw[-2] | (raw[-1] << 8)):
                    seq = raw[2]
                    frame = _new(Frame, (_new(entry[0], entry[1](raw, 5)), seq, raw[3], part))
                else:
                    try:
                        frame = decode_frame(part)
                    except FrameError as err:
                        name = _COUNTER[type(err)]
                        setattr(stats, name, getattr(stats, name) + 1)
                        append(err)
                        if type(err) is not UnknownMessageError:
                            continue
                        # SPEC §4 step 8: a CRC-valid frame of an id we do not know (a newer
                        # minor version's message) was sent, not lost: its sequence number
                        # counts as seen, so it is not taken for line loss.
                        frame = None
                        seq = err.seq
                    else:
                        seq = frame.seq
                if last is not None and (seq - last) & 0xFF != 1:  # (in order: one compare)
                    step = (seq - last) & 0xFF
                    if step == 0:
                        repeats += 1
                    else:
                        gaps += step - 1
                last = seq
                if frame is not None:
                    frames += 1
                    append(frame)
            self._last_seq = last
            self._count_frames(frames, gaps, repeats)
        else:
            tail = data  # no delimiter yet (one byte at a time, say): nothing to decode
        return self._keep_tail(out, tail)

    def _count_frames(self, frames: int, gaps: int, repeats: int) -> None:
        """Add one feed's decoded frames, sequence gaps and repeats to the stats."""
        if frames:
            stats = self.stats
            stats.frames += frames
            if gaps:
                stats.seq_gaps += gaps
            if repeats:
                stats.seq_repeats += repeats

    def _keep_tail(self, out: list[Frame | FrameError], tail: bytes) -> list[Frame | FrameError]:
        """Hold the bytes after the last delimiter, or report and drop an oversized run."""
        stats = self.stats
        if self._discarding:
            tail = b""
        elif len(tail) > MAX_ENCODED:
            stats.length_errors += 1
            out.append(LengthError(f"oversized frame: more than {MAX_ENCODED} bytes without a "
                                   "delimiter", raw=tail[:MAX_ENCODED]))
            self._discarding = True
            tail = b""
        self._buf = tail
        return out

    @property
    def pending(self) -> int:
        """Bytes held while waiting for a delimiter."""
        return len(self._buf)


class CStreamDecoder(PyStreamDecoder):
    """:class:`PyStreamDecoder` with the loop over delimited runs in C (protocol._cframe).

    The C loop decodes a valid frame of a numeric message of exactly this version's size and
    hands every other run to :func:`decode_frame`, as the Python loop does.
    """

    def __init__(self) -> None:
        super().__init__()
        self._slow = self._decode_other  # bound once: the C loop calls it per unusual run

    def _decode_other(self, part: bytes) -> Frame | FrameError:
        try:
            return decode_frame(part)
        except FrameError as err:
            name = _COUNTER[type(err)]
            setattr(self.stats, name, getattr(self.stats, name) + 1)
            return err

    def feed(self, data: bytes) -> list[Frame | FrameError]:
        stats = self.stats
        stats.bytes += len(data)
        if self._buf:
            data = self._buf + data
        elif type(data) is not bytes:
            data = bytes(data)  # (bytearray, memoryview: the C loop reads bytes)
        if 0 not in data:
            return self._keep_tail([], data)
        last = self._last_seq
        out, tail, frames, gaps, repeats, last = _cframe.feed_split(
            data, self._discarding, -1 if last is None else last, self._slow)
        self._discarding = False
        self._last_seq = None if last < 0 else last
        self._count_frames(frames, gaps, repeats)
        return self._keep_tail(out, tail)


def _load_c_path() -> ModuleType | None:
    """protocol._cframe bound to this message table, or None (not built, disabled by
    ``GYROBOT_PURE_PYTHON=1``, or generated from another table: then a warning says so)."""
    if os.environ.get("GYROBOT_PURE_PYTHON"):
        return None
    try:
        from protocol import _cframe as mod
    except ImportError:
        return None
    try:
        if getattr(mod, "API", None) != _CFRAME_API:
            raise ValueError(f"built for API {getattr(mod, 'API', 1)}, this code needs "
                             f"{_CFRAME_API}")
        for mdef in REGISTRY.values():
            mod.register(mdef.cls, mdef.msg_id, tuple(f.name for f in mdef.fields), mdef.size)
        mod.bind(Frame, _encode_general, UnknownMessageError)
    except (ValueError, TypeError) as exc:
        warnings.warn(f"protocol._cframe not used: {exc} (rebuild: python -m protocol.cbuild)",
                      RuntimeWarning, stacklevel=2)
        return None
    return mod


_CFRAME_API = 2  # protocol/_cframe.c's API constant: the glue this module calls


_cframe = _load_c_path()
#: True where the frame encoder and the decoder's loop run in C (protocol._cframe).
C_FRAME_PATH: bool = _cframe is not None

if _cframe is not None:
    class CFrameEncoder(_cframe.Encoder):
        """:class:`PyFrameEncoder` in C: the same bytes, counters (``seq``, ``frames``,
        ``bytes``) and errors; values the C path cannot take go through the Python one."""

    FrameEncoder: type[PyFrameEncoder] = CFrameEncoder
    StreamDecoder: type[PyStreamDecoder] = CStreamDecoder
else:
    FrameEncoder = PyFrameEncoder
    StreamDecoder = PyStreamDecoder
