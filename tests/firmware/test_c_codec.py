"""The generated C codec against the Python one, message by message, through the real host
library (libgyrobot.so, loaded with ctypes): the same payload bytes from the same values, the
same values from any payload bytes (zero-fill and truncation included), the same verdict and
limit from validation, the same frames."""

from __future__ import annotations

import ctypes
import struct
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import REGISTRY, decode_payload, encode_frame, encode_payload, validate
from protocol.constants import MAX_WIRE
from protocol.schema import INT_TYPES, Message, MessageDef, WireField

_KINDS = ("u8", "i8", "u16", "i16", "u32", "i32", "text")
_CODES = {"u8": "B", "i8": "b", "u16": "H", "i16": "h", "u32": "I", "i32": "i"}
BUF = 512  # bytes, more than any gp_message_t


class FieldDesc(ctypes.Structure):
    _fields_ = [("name", ctypes.c_char_p), ("offset", ctypes.c_uint16),
                ("wire_offset", ctypes.c_uint8), ("kind", ctypes.c_uint8),
                ("size", ctypes.c_uint8)]


class MsgDesc(ctypes.Structure):
    _fields_ = [("msg_id", ctypes.c_uint8), ("size", ctypes.c_uint8),
                ("field_count", ctypes.c_uint8), ("sim_only", ctypes.c_uint8),
                ("command", ctypes.c_uint8), ("name", ctypes.c_char_p),
                ("fields", ctypes.POINTER(FieldDesc))]


@pytest.fixture(scope="module")
def lib(host_build: Path) -> ctypes.CDLL:
    so = ctypes.CDLL(str(host_build / "libgyrobot.so"))
    so.gp_msg_desc.restype = ctypes.POINTER(MsgDesc)
    so.gp_msg_desc.argtypes = [ctypes.c_uint8]
    so.gp_encode_payload.restype = ctypes.c_int32
    so.gp_encode_payload.argtypes = [ctypes.c_uint8, ctypes.c_void_p, ctypes.c_void_p]
    so.gp_decode_payload.restype = ctypes.c_bool
    so.gp_decode_payload.argtypes = [ctypes.c_uint8, ctypes.c_char_p, ctypes.c_size_t,
                                     ctypes.c_void_p]
    so.gp_validate.restype = ctypes.c_int
    so.gp_validate.argtypes = [ctypes.c_uint8, ctypes.c_void_p,
                               ctypes.POINTER(ctypes.c_int64)]
    so.gp_frame_encode_msg.restype = ctypes.c_size_t
    so.gp_frame_encode_msg.argtypes = [ctypes.c_uint8, ctypes.c_uint8, ctypes.c_uint8,
                                       ctypes.c_void_p, ctypes.c_void_p]
    so.gp_msg_size.restype = ctypes.c_int32
    so.gp_msg_size.argtypes = [ctypes.c_uint8]
    return so


def _fields(lib: ctypes.CDLL, mdef: MessageDef) -> list[FieldDesc]:
    desc = lib.gp_msg_desc(mdef.msg_id).contents
    return [desc.fields[i] for i in range(desc.field_count)]


def to_c(lib: ctypes.CDLL, msg: Message) -> ctypes.Array[ctypes.c_char]:
    buf = ctypes.create_string_buffer(BUF)
    for fd, value in zip(_fields(lib, msg.DEF), msg, strict=True):
        if _KINDS[fd.kind] == "text":
            raw = str(value).encode("utf-8")
            ctypes.memmove(ctypes.addressof(buf) + fd.offset, raw.ljust(fd.size, b"\0"), fd.size)
        else:
            struct.pack_into("=" + _CODES[_KINDS[fd.kind]], buf, fd.offset, value)
    return buf


def from_c(lib: ctypes.CDLL, mdef: MessageDef, buf: ctypes.Array[ctypes.c_char]) -> list[object]:
    out: list[object] = []
    for fd in _fields(lib, mdef):
        if _KINDS[fd.kind] == "text":
            raw = buf.raw[fd.offset:fd.offset + fd.size]
            if 0 in raw:  # decoded text has one form: zero after its first NUL
                assert raw[raw.index(0):] == bytes(fd.size - raw.index(0))
            out.append(raw.split(b"\0", 1)[0].decode("utf-8", "replace"))
        else:
            out.append(struct.unpack_from("=" + _CODES[_KINDS[fd.kind]], buf, fd.offset)[0])
    return out


def _full_range(f: WireField) -> st.SearchStrategy[object]:
    if f.is_text:
        return st.binary(max_size=f.size).map(lambda b: b.decode("latin-1")).filter(
            lambda s, n=f.size: len(s.encode("utf-8")) <= n)
    _, _, lo, hi = INT_TYPES[f.type]
    return st.integers(lo, hi)


def any_message() -> st.SearchStrategy[Message]:
    """Every message type, every field anywhere in its wire type (in range or not)."""
    return st.sampled_from(sorted(REGISTRY)).flatmap(
        lambda i: st.builds(REGISTRY[i].cls, *[_full_range(f) for f in REGISTRY[i].fields]))


def test_descriptors_follow_the_table(lib: ctypes.CDLL) -> None:
    for mdef in REGISTRY.values():
        desc = lib.gp_msg_desc(mdef.msg_id).contents
        assert desc.name.decode() == mdef.name
        assert desc.size == mdef.size == lib.gp_msg_size(mdef.msg_id)
        assert bool(desc.sim_only) == mdef.sim_only and bool(desc.command) == mdef.command
        offset = 0
        for fd, f in zip(_fields(lib, mdef), mdef.fields, strict=True):
            assert (fd.name.decode(), fd.wire_offset, fd.size) == (f.name, offset, f.size)
            assert _KINDS[fd.kind] == ("text" if f.is_text else f.type)
            offset += f.size
    known = set(REGISTRY)
    assert all(not lib.gp_msg_desc(i) and lib.gp_msg_size(i) == -1
               for i in range(256) if i not in known)


@settings(max_examples=250, deadline=None)
@given(any_message(), st.integers(0, 255), st.sampled_from([0, 1, 2, 3, 0x80]))
def test_c_encodes_every_message_as_python(lib: ctypes.CDLL, msg: Message, seq: int,
                                           flags: int) -> None:
    buf = to_c(lib, msg)
    out = ctypes.create_string_buffer(BUF)
    n = lib.gp_encode_payload(msg.MSG_ID, buf, out)
    assert out.raw[:n] == encode_payload(msg)
    wire = ctypes.create_string_buffer(MAX_WIRE + 8)
    n = lib.gp_frame_encode_msg(msg.MSG_ID, seq, flags, buf, wire)
    assert wire.raw[:n] == encode_frame(msg, seq, flags)


@settings(max_examples=400, deadline=None)
@given(st.sampled_from(sorted(REGISTRY)), st.data())
def test_c_decodes_any_payload_as_python(lib: ctypes.CDLL, msg_id: int,
                                         data: st.DataObject) -> None:
    size = REGISTRY[msg_id].size
    payload = data.draw(st.binary(max_size=size + 6))  # short (zero-fill) to long (ignored)
    buf = ctypes.create_string_buffer(b"\xa5" * BUF, BUF)
    assert lib.gp_decode_payload(msg_id, payload, len(payload), buf)
    assert from_c(lib, REGISTRY[msg_id], buf) == list(decode_payload(msg_id, payload))


@settings(max_examples=300, deadline=None)
@given(any_message())
def test_c_validates_as_python(lib: ctypes.CDLL, msg: Message) -> None:
    limit = ctypes.c_int64(12345)
    got = lib.gp_validate(msg.MSG_ID, to_c(lib, msg), ctypes.byref(limit))
    err = validate(msg)
    if err is None:
        assert got == -1
        return
    lo, hi = msg.DEF.fields[err.index].range
    assert (got, limit.value) == (err.index, lo if err.value < lo else hi)


def test_unknown_ids_are_refused(lib: ctypes.CDLL) -> None:
    buf = ctypes.create_string_buffer(BUF)
    assert lib.gp_encode_payload(0x7E, buf, buf) == -1
    assert not lib.gp_decode_payload(0x7E, b"\x01", 1, buf)
    assert lib.gp_frame_encode_msg(0x7E, 0, 0, buf, buf) == 0
