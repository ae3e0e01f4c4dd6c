"""The C frame path (protocol._cframe) against the pure-Python one: same bytes, counters,
frames, errors and statistics, on every message and on broken input."""

from __future__ import annotations

import random

import pytest
from frame_paths import require_c_path
from hypothesis import given, settings
from hypothesis import strategies as st
from protocol_strategies import messages_of

from protocol import ALL_MESSAGES, EncodeError, Event, Frame, Telemetry, encode_frame, framing
from protocol.samples import realistic
from protocol.schema import Message


@pytest.fixture(autouse=True)
def _c_path() -> None:
    require_c_path()


def _outcome(item: Frame | Exception) -> object:
    if isinstance(item, Frame):
        return item
    return (type(item), str(item), getattr(item, "raw", None))


@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.DEF.name)
@settings(max_examples=40, derandomize=True, deadline=None)
@given(data=st.data(), seq=st.integers(0, 255), flags=st.sampled_from([0, 2, 0x80]))
def test_encoders_agree_on_every_message(cls: type[Message], data: st.DataObject, seq: int,
                                         flags: int) -> None:
    msgs = [data.draw(messages_of(cls)) for _ in range(3)]
    c, py = framing.CFrameEncoder(seq), framing.PyFrameEncoder(seq)
    assert type(framing.FrameEncoder()) is framing.CFrameEncoder
    for m in msgs:
        assert c.encode(m, flags) == py.encode(m, flags)
        assert c.encode(m) == py.encode(m)
    assert (c.seq, c.frames, c.bytes) == (py.seq, py.frames, py.bytes)
    wire = encode_frame(msgs[0], seq, flags)  # the C call behind encode_frame()
    framing._cframe, saved = None, framing._cframe
    try:
        assert wire == encode_frame(msgs[0], seq, flags)
    finally:
        framing._cframe = saved


@pytest.mark.parametrize("bad", [
    {"state": 256}, {"state": -1}, {"yaw_mdeg": 2**31}, {"cmd_left_mm_s": -2**15 - 1},
    {"time_ms": 2**32}, {"time_ms": 2**80}, {"x_mm": 1.5}, {"flags": "x"},
])
def test_values_that_do_not_fit_raise_the_same_encode_error(bad: dict[str, object]) -> None:
    msg = next(m for m in realistic() if isinstance(m, Telemetry))._replace(**bad)
    errors = []
    for enc in (framing.CFrameEncoder(7), framing.PyFrameEncoder(7)):
        with pytest.raises(EncodeError) as info:
            enc.encode(msg)
        errors.append((str(info.value), enc.seq, enc.frames, enc.bytes))
    assert errors[0] == errors[1]
    assert errors[0][1:] == (7, 0, 0)  # nothing counted for a frame not sent


def test_seq_flags_and_odd_arguments_behave_as_in_python() -> None:
    tel = next(m for m in realistic() if isinstance(m, Telemetry))
    c, py = framing.CFrameEncoder(-1), framing.PyFrameEncoder(-1)  # seq & 0xFF
    assert c.seq == py.seq == 255
    assert c.encode(msg=tel, flags=1) == py.encode(msg=tel, flags=1)
    assert c.seq == py.seq == 0  # wrapped
    c.seq = py.seq = 300  # only a caller that sets .seq itself can do this
    for enc in (c, py):
        with pytest.raises(EncodeError):
            enc.encode(tel)
    with pytest.raises(TypeError):
        c.encode()
    with pytest.raises(TypeError):
        c.encode(tel, 0, 1)
    with pytest.raises(TypeError):
        c.encode(tel, colour=1)
    with pytest.raises(EncodeError):
        c.encode(("not", "a", "message"))
    short = tuple.__new__(Telemetry, (1, 2))  # a tuple of the class but the wrong length
    with pytest.raises(EncodeError):
        c.encode(short)
    c.extra = 1  # a Python subclass: instances take attributes as PyFrameEncoder's do
    text = Event(1, 2, 3, 4, "text goes through the Python path")
    assert framing.CFrameEncoder(9).encode(text) == framing.PyFrameEncoder(9).encode(text)


def _broken_stream(rng: random.Random) -> bytes:
    enc = framing.PyFrameEncoder(rng.randrange(256))
    parts = [enc.encode(m) for m in realistic() * 3]
    for _ in range(12):
        i = rng.randrange(len(parts))
        frame = bytearray(parts[i])
        what = rng.randrange(5)
        if what == 0 and len(frame) > 3:  # a bit flip: CRC (or COBS) error
            k = rng.randrange(len(frame) - 1)
            frame[k] ^= 1 << rng.randrange(8)
        elif what == 1:
            frame = bytearray(rng.randbytes(rng.randrange(1, 40))) + b"\x00"  # noise
        elif what == 2:
            del parts[i]  # a sequence gap
            continue
        elif what == 3:
            frame = bytearray(b"\x01" * 300) + b"\x00"  # an oversized run
        else:
            parts.insert(i, parts[i])  # a repeat
        parts[i] = bytes(frame)
    return b"".join(parts)


@pytest.mark.parametrize("seed", range(12))
def test_decoders_agree_on_broken_streams_in_any_chunking(seed: int) -> None:
    rng = random.Random(seed)
    stream = _broken_stream(rng)
    c, py = framing.CStreamDecoder(), framing.PyStreamDecoder()
    got_c: list[object] = []
    got_py: list[object] = []
    i = 0
    while i < len(stream):
        n = rng.choice([1, 2, 7, 51, 300, 4096])
        chunk = stream[i:i + n]
        i += n
        got_c += [_outcome(x) for x in c.feed(bytearray(chunk) if n == 7 else chunk)]
        got_py += [_outcome(x) for x in py.feed(chunk)]
        assert c.pending == py.pending
    assert got_c == got_py
    assert c.stats == py.stats
    assert c.stats.frames > 0 and c.stats.errors > 0


@settings(max_examples=200, derandomize=True, deadline=None)
@given(st.lists(st.binary(max_size=300), max_size=8))
def test_decoders_agree_on_any_bytes(chunks: list[bytes]) -> None:
    c, py = framing.CStreamDecoder(), framing.PyStreamDecoder()
    for chunk in chunks:
        assert [_outcome(x) for x in c.feed(chunk)] == [_outcome(x) for x in py.feed(chunk)]
    assert c.stats == py.stats
