"""Transports: pyserial URLs and paths, typed port errors, the in-memory pair."""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator

import pytest
from gs_fakedevice import PtyPort

from groundstation.errors import LinkClosed, PortError
from groundstation.link import MemoryTransport, SerialTransport


def test_missing_device_path_names_port_and_os_reason() -> None:
    t = SerialTransport("/dev/ttyDOESNOTEXIST0")
    with pytest.raises(PortError) as info:
        t.open()
    assert str(info.value) == "/dev/ttyDOESNOTEXIST0: No such file or directory"
    assert info.value.port == "/dev/ttyDOESNOTEXIST0"


def test_refused_socket_url_is_a_port_error() -> None:
    with socket.socket() as s:  # a port that was free a moment ago: nothing listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    url = f"socket://127.0.0.1:{port}"
    with pytest.raises(PortError) as info:
        SerialTransport(url).open()
    assert info.value.port == url
    assert "refused" in info.value.reason.lower()


def test_loop_url_reads_back_in_chunks() -> None:
    with SerialTransport("loop://") as t:
        t.write(b"abc\x00def\x00")
        got = b""
        while len(got) < 8:
            got += t.read()
        assert got == b"abc\x00def\x00"


def test_pty_path_round_trip_with_real_pyserial() -> None:
    port = PtyPort()
    try:
        with SerialTransport(port.path, 115200) as t:
            t.write(b"hello\x00")
            assert port.read(2.0) == b"hello\x00"
            port.write(b"x" * 300)
            got = b""
            while len(got) < 300:
                got += t.read()
            assert got == b"x" * 300
    finally:
        port.close()


def test_read_after_close_raises_link_closed() -> None:
    t = SerialTransport("loop://")
    t.open()
    t.close()
    with pytest.raises(LinkClosed):
        t.read()


def test_memory_pair_drops_whole_frames_deterministically() -> None:
    def run() -> tuple[bytes, int]:
        a, b = MemoryTransport.pair(drop_a=0.5, seed=11)
        a.open()
        b.open()
        for i in range(1, 100):
            a.write(bytes([i, i]) + b"\x00")
        return b.read(), a.dropped_frames

    data1, dropped1 = run()
    data2, dropped2 = run()
    assert data1 == data2 and dropped1 == dropped2
    frames = data1.split(b"\x00")[:-1]
    assert 20 < len(frames) < 80
    assert all(len(f) == 2 and f[0] == f[1] for f in frames)  # frames are whole or gone
    assert len(frames) + dropped1 == 99


@pytest.fixture
def pty_transport() -> Iterator[tuple[PtyPort, SerialTransport]]:
    """A pty's device end and the host's transport on it, open."""
    port = PtyPort()
    t = SerialTransport(port.path, 115200)
    t.open()
    yield port, t
    t.close()
    port.close()


def test_pty_read_takes_all_that_waits_in_one_chunk(pty_transport) -> None:
    port, t = pty_transport
    port.write(b"a" * 100 + b"\x00")
    got = t.read()
    while len(got) < 101:  # (the pty may hand it over in parts, never more)
        got += t.read()
    assert got == b"a" * 100 + b"\x00"
    assert t.read() == b""  # nothing waiting: empty after the poll timeout


def test_a_pty_whose_device_side_went_away_is_a_port_error(pty_transport) -> None:
    port, t = pty_transport
    port.close()  # the emulator exited: the slave reads EIO (or nothing) from now on
    with pytest.raises(PortError):
        for _ in range(100):
            t.read()


def test_close_wakes_a_blocked_pty_read(pty_transport) -> None:
    _, t = pty_transport
    got: list[object] = []
    reader = threading.Thread(target=lambda: got.append(_read_until_closed(t)))
    reader.start()
    t.close()
    reader.join(5)
    assert not reader.is_alive() and got == [LinkClosed]


def _read_until_closed(t: SerialTransport) -> object:
    try:
        while True:
            t.read()
    except LinkClosed:
        return LinkClosed
