"""Payload codec: message object <-> payload bytes, compiled once from the message table.

Zero-fill and truncation implement the append-only rule: a payload shorter than this version's
layout is padded with zero bytes, a longer one is cut to the layout (its extra trailing fields
belong to a newer minor version).
"""

from __future__ import annotations

import struct
from collections.abc import Callable

import protocol.messages  # noqa: F401  (registers the table)
from protocol.errors import EncodeError, UnknownMessageError, ValidationError
from protocol.schema import REGISTRY, Message, MessageDef

Packer = Callable[[Message], bytes]
Unpacker = Callable[[bytes], Message]


def _compile(mdef: MessageDef) -> tuple[Packer, Unpacker]:
    layout = mdef.layout
    cls = mdef.cls
    new = tuple.__new__
    text = [(i, f.size, f.name) for i, f in enumerate(mdef.fields) if f.is_text]
    if not text:
        pack_values = layout.pack
        unpack_values = layout.unpack

        def pack(msg: Message) -> bytes:
            return pack_values(*msg)

        def unpack(payload: bytes) -> Message:
            return new(cls, unpack_values(payload))

        return pack, unpack

    def pack_text(msg: Message) -> bytes:
        values = list(msg)
        for i, size, name in text:
            raw = str(values[i]).encode("utf-8")
            if len(raw) > size:
                raise EncodeError(f"{mdef.name}.{name}: {len(raw)} bytes of text, max {size}")
            values[i] = raw
        return layout.pack(*values)

    def unpack_text(payload: bytes) -> Message:
        values = list(layout.unpack(payload))
        for i, _, _ in text:
            values[i] = values[i].split(b"\x00", 1)[0].decode("utf-8", "replace")
        return new(cls, values)

    return pack_text, unpack_text


class FastPath:
    """Per-message precompiled layout for the frame codec's hot path (numeric messages only).

    ``pack_frame`` packs header and payload in one call, ``pack`` the payload alone (the framing
    layer prepends a precomputed header); ``unpack_from(raw, 5)`` reads the payload in place, so
    the hot path copies no slices.
    """

    __slots__ = ("cls", "msg_id", "pack", "pack_frame", "sim", "size", "unpack_from")

    def __init__(self, mdef: MessageDef) -> None:
        self.cls = mdef.cls
        self.msg_id = mdef.msg_id
        self.size = mdef.size
        self.sim = 0x01 if mdef.sim_only else 0  # FrameFlags.SIM
        self.pack_frame = struct.Struct("<BBBBB" + mdef.layout.format[1:]).pack
        self.pack = mdef.layout.pack
        self.unpack_from = mdef.layout.unpack_from


_PACKERS: dict[type[Message], Packer] = {}
#: msg_id -> (unpacker, layout size)
UNPACKERS: dict[int, tuple[Unpacker, int]] = {}
#: class / msg_id -> FastPath, for messages without text fields
FAST_BY_CLASS: dict[type[Message], FastPath] = {}
FAST_BY_ID: dict[int, FastPath] = {}
for _mdef in REGISTRY.values():
    _p, _u = _compile(_mdef)
    _PACKERS[_mdef.cls] = _p
    UNPACKERS[_mdef.msg_id] = (_u, _mdef.size)
    if not any(f.is_text for f in _mdef.fields):
        FAST_BY_CLASS[_mdef.cls] = FAST_BY_ID[_mdef.msg_id] = FastPath(_mdef)


def encode_payload(msg: Message) -> bytes:
    """The payload bytes of ``msg``; :class:`EncodeError` if a value does not fit its type."""
    try:
        return _PACKERS[type(msg)](msg)
    except KeyError:
        raise EncodeError(f"{type(msg).__name__} is not in the message table") from None
    except (struct.error, TypeError, AttributeError) as exc:
        raise EncodeError(f"{msg.DEF.name}: {exc}") from None


def decode_payload(msg_id: int, payload: bytes) -> Message:
    """Decode a payload of message ``msg_id`` with zero-fill of missing trailing bytes."""
    try:
        unpack, size = UNPACKERS[msg_id]
    except KeyError:
        raise UnknownMessageError(f"unknown message id 0x{msg_id:02X}", msg_id=msg_id) from None
    n = len(payload)
    if n != size:
        payload = payload + bytes(size - n) if n < size else payload[:size]
    return unpack(payload)


def validate(msg: Message) -> ValidationError | None:
    """The first field of ``msg`` outside its declared range, or ``None`` if all are in range."""
    for index, f in enumerate(msg.DEF.fields):
        value = getattr(msg, f.name)
        if f.is_text:
            if not isinstance(value, str) or len(value.encode("utf-8")) > f.size:
                return ValidationError(f"{f.name}: text longer than {f.size} bytes",
                                       field=f.name, index=index, value=value)
            continue
        lo, hi = f.range
        if not isinstance(value, int) or isinstance(value, bool) or not lo <= value <= hi:
            return ValidationError(f"{f.name}={value!r} outside {lo}..{hi} {f.unit}".rstrip(),
                                   field=f.name, index=index, value=value)
    return None
