"""Older minor versions derived from the one table (SPEC §5): layouts, hashes, codecs."""

from __future__ import annotations

import pytest

from protocol import SCHEMA_HASH, Ack, Heartbeat, StreamDecoder, schema_hash
from protocol.constants import PROTOCOL_MINOR
from protocol.schema import REGISTRY, Direction, Message, message, wire
from protocol.versions import MINORS, check_minor, encode_frame_at, schema_hash_at, seen_at

HASH_1_0 = 0xC9AF5884  # what every 1.0 peer sent (SPEC.md of 1.0, vectors.json of 1.0)


def test_the_1_0_subset_of_the_table_hashes_to_the_1_0_hash() -> None:
    assert PROTOCOL_MINOR == 1 and MINORS == (0, 1)
    assert schema_hash_at(0) == HASH_1_0
    assert schema_hash_at(1) == SCHEMA_HASH == schema_hash() != HASH_1_0


def test_a_1_0_sender_puts_the_1_0_layout_on_the_wire() -> None:
    ack = Ack(5, 0x10, 2, 100, 255, 0, 1234)
    (frame,) = StreamDecoder().feed(encode_frame_at(ack, 3, 0, 0))
    assert frame.msg == ack._replace(time_ms=0)  # zero-filled by the 1.1 reader
    assert frame.msg.DEF.size_at(0) == 10 and frame.msg.DEF.size == 14
    hb = Heartbeat(1, 2, 3, 4)
    assert encode_frame_at(hb, 1, 0, 0) == encode_frame_at(hb, 1, 0, 1)  # unchanged messages


def test_a_1_0_receiver_ignores_what_1_1_appended() -> None:
    ack = Ack(5, 0x10, 2, 100, 255, 0, 1234)
    assert seen_at(ack, 0).time_ms == 0 and seen_at(ack, 1) is ack


def test_unknown_minor_versions_are_refused() -> None:
    with pytest.raises(ValueError, match=r"1\.0 to 1\.1"):
        check_minor(2)


def test_fields_can_only_be_appended_in_version_order() -> None:
    with pytest.raises(ValueError, match="only appended"):
        @message(0x7D, Direction.TO_HOST)
        class Bad(Message):
            late: int = wire("u8", since=(1, 1))
            early: int = wire("u8")
    assert 0x7D not in REGISTRY
