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
from groundstation.link.session import HostSession
from protocol import Ack, Frame, ParamGet, ResultCode
from protocol.fuzz import mutate, seed_frames


class Client:
    """A PARAM_GET client on the ground station's session (its ids, encoder and decoder);
    sent by hand, not through the command manager, so nothing is retried: one answer or none."""

    def __init__(self, port: serial.Serial) -> None:
        self.port = port
        self.session = HostSession(port=port.name, now=time.monotonic())

    def round_trip(self, timeout: float = 20.0) -> bool:
        """A PARAM_GET answered by its ACK: the device still understands us."""
        session = self.session
        rid = session.request_id()
        session.send_raw(b"\x00")  # ends whatever the garbage left open
        session.send(ParamGet(rid, 1))
        self.port.write(session.data_to_send())
        self.port.timeout = 0.05
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for item in session.feed(self.port.read(4096), time.monotonic()):
                if (isinstance(item, Frame) and isinstance(item.msg, Ack)
                        and item.msg.request_id == rid):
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
