"""The emulator fuzzed over a real pty: after any garbage it keeps answering valid frames."""

from __future__ import annotations

import random
import time
from collections.abc import Iterator

import pytest
import serial
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from firmware_emulator.server import EmulatorServer
from protocol import Ack, Frame, ParamGet, ResultCode, StreamDecoder, encode_frame
from protocol.fuzz import mutate, seed_frames


class Client:
    def __init__(self, port: serial.Serial) -> None:
        self.port = port
        self.decoder = StreamDecoder()
        self.rid = 0

    def round_trip(self, timeout: float = 3.0) -> bool:
        """A PARAM_GET answered by its ACK: the device still understands us."""
        self.rid = self.rid % 0xFFFF + 1
        self.port.write(b"\x00" + encode_frame(ParamGet(self.rid, 1), self.rid & 0xFF))
        self.port.timeout = 0.05
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for item in self.decoder.feed(self.port.read(4096)):
                if (isinstance(item, Frame) and isinstance(item.msg, Ack)
                        and item.msg.request_id == self.rid):
                    return item.msg.result == ResultCode.COMPLETED
        return False


@pytest.fixture(scope="module")
def client() -> Iterator[Client]:
    server = EmulatorServer(speedup="max")
    path = server.start()
    port = serial.Serial(path, 115200, timeout=0.05)
    try:
        c = Client(port)
        assert c.round_trip()
        yield c
    finally:
        port.close()
        server.stop()


CORPUS = seed_frames()


@settings(max_examples=40, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(garbage=st.one_of(st.binary(max_size=700),
                         st.integers(0, 2**32).map(lambda s: mutate(random.Random(s), CORPUS))))
@pytest.mark.slow
def test_emulator_keeps_answering_after_any_garbage(client: Client, garbage: bytes) -> None:
    client.port.write(garbage)
    assert client.round_trip(), f"no answer after {garbage[:64].hex()}"
