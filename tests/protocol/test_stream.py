"""The streaming decoder: chunking invariance, resync, typed errors, bounded memory."""

from __future__ import annotations

import random

import frame_paths
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import (
    MAX_ENCODED,
    CmdStraight,
    CrcError,
    Event,
    Frame,
    FrameEncoder,
    FrameError,
    Heartbeat,
    LengthError,
    SimTruth,
    StreamDecoder,
    Telemetry,
    UnknownMessageError,
    VersionError,
)
from protocol.samples import realistic

_frame_path = frame_paths.each_path  # (autouse) every test here runs on both frame paths


def _outcomes(items: list) -> list:
    return [(type(i).__name__, i.msg if isinstance(i, Frame) else None) for i in items]


def _mixed_stream() -> bytes:
    enc = FrameEncoder(250)
    parts = [enc.encode(m) for m in realistic()]
    parts.insert(3, b"\x13\x37garbage\x00")
    parts.insert(7, b"\x00\x00")
    return b"".join(parts)


def test_same_stream_split_at_every_offset_decodes_the_same() -> None:
    stream = _mixed_stream()
    whole = _outcomes(StreamDecoder().feed(stream))
    assert sum(1 for kind, _ in whole if kind == "Frame") == len(realistic())
    for cut in range(len(stream) + 1):
        dec = StreamDecoder()
        got = _outcomes(dec.feed(stream[:cut]) + dec.feed(stream[cut:]))
        assert got == whole, f"split at {cut}"


def test_byte_by_byte_and_random_chunks_decode_the_same() -> None:
    stream = _mixed_stream()
    whole = _outcomes(StreamDecoder().feed(stream))
    dec = StreamDecoder()
    assert _outcomes([i for b in stream for i in dec.feed(bytes((b,)))]) == whole
    rng = random.Random(1234)
    dec, pos, items = StreamDecoder(), 0, []
    while pos < len(stream):
        n = rng.randint(1, 97)
        items += dec.feed(stream[pos:pos + n])
        pos += n
    assert _outcomes(items) == whole


@settings(max_examples=300, derandomize=True, deadline=None)
@given(garbage=st.binary(max_size=600))
def test_resync_after_garbage(garbage: bytes) -> None:
    hb = Heartbeat(5, 4, 0, 0)
    enc = FrameEncoder()
    dec = StreamDecoder()
    items = dec.feed(garbage + b"\x00" + enc.encode(hb))
    assert isinstance(items[-1], Frame) and items[-1].msg == hb
    assert all(isinstance(i, (Frame, FrameError)) for i in items)


@settings(max_examples=400, derandomize=True, deadline=None)
@given(chunks=st.lists(st.binary(max_size=300), max_size=12))
def test_any_input_yields_only_frames_and_typed_errors(chunks: list[bytes]) -> None:
    dec = StreamDecoder()
    for chunk in chunks:
        for item in dec.feed(chunk):
            assert isinstance(item, (Frame, FrameError))
        assert dec.pending <= MAX_ENCODED  # memory stays bounded


def test_bit_flips_are_caught_by_the_crc() -> None:
    wire = bytearray(FrameEncoder().encode(Telemetry(time_ms=1, yaw_mdeg=-5, x_mm=1234)))
    rng = random.Random(7)
    caught = 0
    for _ in range(200):
        corrupted = bytearray(wire)
        i = rng.randrange(len(wire) - 1)
        corrupted[i] ^= 1 << rng.randrange(8)
        if 0 in corrupted[:-1]:
            continue  # the flip made a delimiter: a framing matter, tested elsewhere
        items = StreamDecoder().feed(bytes(corrupted))
        assert len(items) == 1 and isinstance(items[0], FrameError)
        caught += 1
    assert caught > 150


def test_oversized_run_is_one_error_and_memory_stays_bounded() -> None:
    dec = StreamDecoder()
    errors = []
    for _ in range(100):
        errors += dec.feed(b"\x55" * 1000)
        assert dec.pending <= MAX_ENCODED
    assert len(errors) == 1 and isinstance(errors[0], LengthError)
    items = dec.feed(b"\x00" + FrameEncoder().encode(CmdStraight(1, 2, 3)))
    assert [type(i) for i in items] == [Frame]


def test_version_mismatch_is_not_reported_as_noise() -> None:
    from protocol.framing import encode_frame

    items = StreamDecoder().feed(encode_frame(Heartbeat(1, 2, 0, 0), version=2))
    assert isinstance(items[0], VersionError) and items[0].version == 2
    assert items[0].msg_id == Heartbeat.MSG_ID


def test_unknown_id_and_bad_crc_are_typed_and_counted() -> None:
    from protocol.framing import encode_raw_frame

    dec = StreamDecoder()
    items = dec.feed(encode_raw_frame(1, 0x7F, 0, 0, b"\x01")
                     + encode_raw_frame(1, 3, 1, 0, b"", crc_xor=1))
    assert isinstance(items[0], UnknownMessageError) and items[0].msg_id == 0x7F
    assert isinstance(items[1], CrcError)
    assert (dec.stats.unknown_ids, dec.stats.crc_errors, dec.stats.frames) == (1, 1, 0)


def test_sequence_gaps_and_wrap_are_counted() -> None:
    enc = FrameEncoder(253)
    dec = StreamDecoder()
    frames = [enc.encode(Heartbeat()) for _ in range(8)]
    dec.feed(b"".join(frames[:3]))  # 253, 254, 255
    dec.feed(frames[5] + frames[6])  # 2, 3: frames 0 and 1 lost
    assert dec.stats.seq_gaps == 2
    dec.feed(frames[6])
    assert dec.stats.seq_repeats == 1


def test_sim_only_messages_carry_the_sim_flag() -> None:
    item = StreamDecoder().feed(FrameEncoder().encode(SimTruth(time_ms=3)))[0]
    assert item.flags & 0x01
    assert not StreamDecoder().feed(FrameEncoder().encode(Event(text="hi")))[0].flags & 0x01
