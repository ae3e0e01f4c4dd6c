"""The firmware's TX buffer: dropping, precedence of control frames, draining, sequence numbers.

Every case runs against the Python model (txqueue.py) and the C firmware's txqueue.c (through
the native build), which must agree byte for byte.
"""

from __future__ import annotations

import ctypes
import random
from collections.abc import Callable
from typing import Protocol

import pytest
from cobs import cobs

import protocol as p
from firmware_emulator.firmware.txqueue import TxQueue
from protocol.framing import Frame, encode_raw_frame

OVERHEAD = 9  # header, CRC, COBS code and delimiter around a payload
BULK_ID, CONTROL_ID = 0x40, 0x41  # (the queue does not look at ids: bulk is the caller's word)


class Queue(Protocol):
    def fits(self, size: int, bulk: bool) -> bool: ...
    def push(self, tag: int, n: int, bulk: bool, msg_id: int | None = None) -> int: ...
    def take(self, max_bytes: int) -> bytes: ...


class ModelQueue:
    def __init__(self, capacity: int) -> None:
        self.q = TxQueue(capacity)

    def fits(self, size: int, bulk: bool) -> bool:
        return self.q.fits(size, bulk)

    def push(self, tag: int, n: int, bulk: bool, msg_id: int | None = None) -> int:
        msg_id = msg_id if msg_id is not None else BULK_ID if bulk else CONTROL_ID
        payload = bytes([tag]) * n
        return self.q.push(lambda seq: encode_raw_frame(1, msg_id, seq, 0, payload),
                           n + OVERHEAD, bulk)

    def take(self, max_bytes: int) -> bytes:
        return self.q.take(max_bytes)


class CQueue:
    def __init__(self, capacity: int) -> None:
        from firmware_emulator.native import library

        lib = library()
        for name, res, args in (
                ("txq_init", None, [ctypes.c_void_p, ctypes.c_uint16]),
                ("txq_fits", ctypes.c_bool, [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_bool]),
                ("txq_push", ctypes.c_uint32, [ctypes.c_void_p, ctypes.c_uint8, ctypes.c_uint8,
                                               ctypes.c_char_p, ctypes.c_uint32, ctypes.c_bool]),
                ("txq_take", ctypes.c_uint32, [ctypes.c_void_p, ctypes.c_char_p,
                                               ctypes.c_uint32])):
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = res, args
        self.lib = lib
        self.q = ctypes.create_string_buffer(1 << 16)  # more than sizeof(txqueue_t), 2.3 KiB
        lib.txq_init(self.q, capacity)

    def fits(self, size: int, bulk: bool) -> bool:
        return bool(self.lib.txq_fits(self.q, size, bulk))

    def push(self, tag: int, n: int, bulk: bool, msg_id: int | None = None) -> int:
        msg_id = msg_id if msg_id is not None else BULK_ID if bulk else CONTROL_ID
        return int(self.lib.txq_push(self.q, msg_id, 0, bytes([tag]) * n, n, bulk))

    def take(self, max_bytes: int) -> bytes:
        out = ctypes.create_string_buffer(max(max_bytes, 1))
        return ctypes.string_at(out, self.lib.txq_take(self.q, out, max_bytes))


Factory = Callable[[int], Queue]


@pytest.fixture(params=["model", "native"])
def make_queue(request: pytest.FixtureRequest) -> Factory:
    return ModelQueue if request.param == "model" else CQueue


def frames(data: bytes) -> list[tuple[int, int, int]]:
    """(seq, tag: the first payload byte or -1, payload length) of each frame in ``data``."""
    raws = [cobs.decode(part) for part in data.split(b"\x00")[:-1]]
    return [(raw[2], raw[5] if raw[4] else -1, raw[4]) for raw in raws]


def test_take_returns_bytes_in_order_and_numbers_frames_as_they_start(make_queue: Factory) -> None:
    q = make_queue(1024)
    q.push(ord("b"), 10, bulk=True)
    q.push(ord("c"), 5, bulk=False)  # nothing has started: it goes first
    first = q.take(15)
    assert len(first) == 15
    rest = q.take(100)
    assert len(rest) == 19 - 15 + 14
    assert frames(first + rest) == [(0, ord("c"), 5), (1, ord("b"), 10)]
    assert q.take(100) == b""


def test_control_frames_go_ahead_of_queued_bulk_each_kind_in_order(make_queue: Factory) -> None:
    q = make_queue(2048)
    for i in range(4):
        q.push(0x10 + i, 40, bulk=True)
    q.push(0x20, 3, bulk=False)
    q.push(0x21, 7, bulk=False)
    q.push(0x14, 40, bulk=True)
    q.push(0x22, 0, bulk=False)
    sent = q.take(4096)
    assert [(s, t) for s, t, _ in frames(sent)] == [
        (0, 0x20), (1, 0x21), (2, -1), (3, 0x10), (4, 0x11), (5, 0x12), (6, 0x13), (7, 0x14)]


def test_the_frame_on_the_wire_finishes_before_a_control_frame(make_queue: Factory) -> None:
    q = make_queue(1024)
    q.push(0x10, 100, bulk=True)
    q.push(0x11, 100, bulk=True)
    head = q.take(30)  # the UART started the first bulk frame
    q.push(0x20, 4, bulk=False)
    sent = head + q.take(4096)
    assert [(s, t) for s, t, _ in frames(sent)] == [(0, 0x10), (1, 0x20), (2, 0x11)]


def test_bulk_frames_leave_a_reserve_and_control_frames_evict_them(make_queue: Factory) -> None:
    q = make_queue(1024)  # reserve 256 bytes
    n = 0
    while q.fits(50, bulk=True):
        q.push(0x10 + n, 50 - OVERHEAD, bulk=True)
        n += 1
    assert n == 15
    assert q.fits(256, bulk=False)
    q.push(0x40, 256 - OVERHEAD, bulk=False)  # fits in the reserve
    assert not q.fits(50, bulk=True)
    assert q.fits(100, bulk=False)  # only by evicting telemetry
    assert q.push(0x41, 100 - OVERHEAD, bulk=False) == 2  # the two oldest bulk frames go
    sent = q.take(4096)
    assert len(sent) == 750 - 100 + 256 + 100
    got = frames(sent)
    # evicted frames never took a number: the stream is gapless
    assert [s for s, _, _ in got] == list(range(len(got)))
    assert [t for _, t, _ in got] == [0x40, 0x41] + [0x10 + i for i in range(2, 15)]


def test_a_frame_already_on_the_wire_is_never_evicted(make_queue: Factory) -> None:
    q = make_queue(256)  # reserve 64 bytes
    q.push(0x10, 150 - OVERHEAD, bulk=True)
    q.take(10)  # the UART started it
    assert not q.fits(200, bulk=False)
    assert q.fits(100, bulk=False)
    assert q.push(0x20, 100 - OVERHEAD, bulk=False) == 0
    rest = q.take(1000)
    assert len(rest) == 140 + 100


def test_model_and_c_give_the_same_bytes_for_a_seeded_mix() -> None:
    rng = random.Random(17)
    queues = [ModelQueue(1024), CQueue(1024)]
    streams: list[list[bytes]] = [[], []]
    for step in range(3000):
        action = rng.random()
        bulk = rng.random() < 0.6
        n = rng.randrange(0, 248) if rng.random() < 0.2 else rng.randrange(0, 60)
        take = rng.randrange(0, 120)
        for q, out in zip(queues, streams, strict=True):
            if action < 0.55:
                fits = q.fits(n + OVERHEAD, bulk)
                out.append(bytes([fits]))
                if fits:
                    out.append(bytes([q.push(step & 0xFF, n, bulk)]))
            else:
                out.append(q.take(take))
    model, c = (b"".join(s) for s in streams)
    assert model == c
    assert queues[0].q.dropped > 20  # evictions and reordering were exercised


def test_a_host_counts_no_loss_or_repeat_in_a_reordered_stream(make_queue: Factory) -> None:
    """Reordering happens before numbering, so the host's gap counting sees no loss."""
    q = make_queue(1024)
    decoder = p.StreamDecoder()
    got: list[Frame] = []
    kinds = ((p.Telemetry, True), (p.SimTruth, True), (p.Ack, False))
    for period in range(200):
        for cls, bulk in kinds:
            if (cls is not p.SimTruth or period % 2) and (bulk or period % 3 == 0):
                q.push(0, cls.DEF.size, bulk, cls.MSG_ID)
        got += decoder.feed(q.take(100))  # the line's share of a period, about
    got += decoder.feed(q.take(1 << 16))
    assert all(isinstance(f, Frame) for f in got)
    names = [type(f.msg).__name__ for f in got]
    assert names.count("Ack") == 67 and names.count("Telemetry") == 200
    assert names.count("SimTruth") == 100
    assert names.index("Ack", 3) < names.index("Telemetry", names.index("Ack", 3) - 1) + 2
    assert decoder.stats.seq_gaps == 0 and decoder.stats.seq_repeats == 0
    assert decoder.stats.errors == 0
