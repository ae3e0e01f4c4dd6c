"""Serving the device on 127.0.0.1:PORT for pyserial ``socket://127.0.0.1:PORT`` URLs.

One client at a time: a second client is accepted and closed at once. When the client goes,
the next one gets a fresh link (nothing left over on the line); the device keeps running.
"""

from __future__ import annotations

import contextlib
import logging
import socket

from .errors import PortClosed, ServePortError

log = logging.getLogger(__name__)


class TcpPort:
    """A listening socket plus at most one connected client."""

    def __init__(self, port: int, host: str = "127.0.0.1") -> None:
        if not (0 <= port <= 65535):
            raise ServePortError(f"TCP port {port}: must be 0 ... 65535")
        self._client: socket.socket | None = None
        try:
            self._listener = socket.create_server((host, port), backlog=2)
        except OSError as exc:
            raise ServePortError(f"cannot listen on {host}:{port}: {exc}") from exc
        self._listener.setblocking(False)
        self.port = self._listener.getsockname()[1]  # the real one when port 0 was asked
        self.address = f"socket://{host}:{self.port}"
        self.clients = 0

    @property
    def connected(self) -> bool:
        return self._client is not None

    def data_fileno(self) -> int | None:
        return None if self._client is None else self._client.fileno()

    def listen_fileno(self) -> int | None:
        return self._listener.fileno()

    def accept(self) -> bool:
        try:
            sock, peer = self._listener.accept()
        except BlockingIOError:
            return False
        except OSError as exc:
            raise ServePortError(f"accept: {exc}") from exc
        if self._client is not None:
            log.warning("refused a second client from %s:%s (one at a time)", *peer[:2])
            sock.close()
            return False
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._client = sock
        self.clients += 1
        log.info("client connected from %s:%s", *peer[:2])
        return True

    def read(self, max_bytes: int) -> bytes:
        if self._client is None:
            return b""
        try:
            data = self._client.recv(max_bytes)
        except BlockingIOError:
            return b""
        except OSError as exc:
            raise PortClosed(f"client: {exc}") from exc
        if not data:
            raise PortClosed("client closed the connection")
        return data

    def write(self, data: bytes | bytearray | memoryview) -> int:
        if self._client is None:
            return 0
        try:
            return self._client.send(data)
        except BlockingIOError:
            return 0
        except OSError as exc:
            raise PortClosed(f"client: {exc}") from exc

    def drop_client(self) -> None:
        if self._client is not None:
            with contextlib.suppress(OSError):
                self._client.close()
            self._client = None
            log.info("client disconnected")

    def close(self) -> None:
        self.drop_client()
        with contextlib.suppress(OSError):
            self._listener.close()
