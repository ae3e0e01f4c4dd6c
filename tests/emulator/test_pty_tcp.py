"""--tcp: the same link on 127.0.0.1 for pyserial socket:// URLs, one client at a time."""

from __future__ import annotations

import socket

from protocol import Heartbeat, Telemetry


def test_socket_url_handshake_and_telemetry(make_server, make_host) -> None:
    server = make_server(tcp_port=0, speedup=20.0)
    url = server.address
    assert url is not None and url.startswith("socket://127.0.0.1:")
    host = make_host(url)
    host.handshake()
    assert host.wait_msg(Telemetry, timeout=30) is not None


def test_a_reconnecting_client_gets_a_fresh_link(make_server, make_host) -> None:
    server = make_server(tcp_port=0, speedup="max")
    first = make_host(server.address)
    first.handshake()
    seen = first.wait_msg(Heartbeat, lambda m: m.time_ms >= 1000, timeout=10)
    assert seen is not None
    first.close()
    second = make_host(server.address)
    second.handshake()  # nothing left over from the first session gets in the way
    hb = second.wait_msg(Heartbeat, timeout=30)
    assert hb is not None and hb.msg.time_ms > seen.msg.time_ms  # the device kept running
    assert second.dec.stats.crc_errors == 0 and second.dec.stats.framing_errors == 0


def test_a_second_client_is_refused(make_server, make_host) -> None:
    server = make_server(tcp_port=0, speedup=1.0)
    host = make_host(server.address)
    host.handshake()
    port = int(server.address.rsplit(":", 1)[1])
    with socket.create_connection(("127.0.0.1", port), timeout=30) as intruder:
        intruder.settimeout(5)
        assert intruder.recv(100) == b""  # closed at once: one client at a time
    assert host.wait_msg(Heartbeat, since=host.mark(), timeout=30) is not None
