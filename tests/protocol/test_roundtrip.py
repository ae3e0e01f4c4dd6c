"""Every message survives encode -> decode over each field's whole range."""

from __future__ import annotations

import frame_paths
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from protocol_strategies import messages_of

from protocol import (
    ALL_MESSAGES,
    CmdStraight,
    EncodeError,
    FrameFlags,
    Hello,
    Telemetry,
    ValidationError,
    decode_frame,
    decode_payload,
    encode_frame,
    encode_payload,
    validate,
)
from protocol.schema import Message

_frame_path = frame_paths.each_path  # (autouse) every test here runs on both frame paths


@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.DEF.name)
@settings(max_examples=60, derandomize=True, deadline=None)
@given(data=st.data(), seq=st.integers(0, 255), flags=st.sampled_from([0, 2]))
def test_round_trip(cls: type[Message], data: st.DataObject, seq: int, flags: int) -> None:
    msg = data.draw(messages_of(cls))
    assert validate(msg) is None
    wire = encode_frame(msg, seq, flags)
    assert wire.endswith(b"\x00") and b"\x00" not in wire[:-1]
    frame = decode_frame(wire[:-1])
    assert frame.msg == msg
    assert frame.seq == seq
    expected_flags = flags | (FrameFlags.SIM if cls.DEF.sim_only else 0)
    assert frame.flags == expected_flags
    assert decode_payload(cls.MSG_ID, encode_payload(msg)) == msg


@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.DEF.name)
def test_si_round_trip(cls: type[Message]) -> None:
    msg = cls(*[("x" if f.is_text else f.range[1]) for f in cls.DEF.fields])
    assert cls.from_si(**msg.to_si()) == msg


def test_si_units() -> None:
    cmd = CmdStraight.from_si(request_id=3, distance=10.0, speed=0.48)
    assert (cmd.distance_mm, cmd.speed_mm_s) == (10_000, 480)
    t = Telemetry(yaw_mdeg=90_000).to_si()
    assert t["yaw"] == pytest.approx(3.14159265 / 2)


def test_out_of_range_is_reported_with_field_and_index() -> None:
    err = validate(CmdStraight(request_id=1, distance_mm=500, speed_mm_s=0))
    assert isinstance(err, ValidationError)
    assert (err.field, err.index, err.value) == ("speed_mm_s", 2, 0)
    assert validate(CmdStraight(request_id=0, distance_mm=1, speed_mm_s=1)).field == "request_id"


def test_values_that_do_not_fit_the_type_raise_encode_error() -> None:
    with pytest.raises(EncodeError):
        encode_frame(CmdStraight(request_id=70_000, distance_mm=1, speed_mm_s=1))
    with pytest.raises(EncodeError):
        encode_frame(Hello(host_name="x" * 17))
    with pytest.raises(EncodeError):
        encode_frame(CmdStraight(request_id=1, distance_mm="far", speed_mm_s=1))
