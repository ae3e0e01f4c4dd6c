"""Serving the device on a pseudo-terminal, which pyserial opens like a real serial port.

A fresh pty slave is canonical and echoes, so it is put in raw mode at once; the emulator keeps
its own descriptor of the slave open for its whole life, because reads on the master fail with
EIO whenever no descriptor of the slave is open (between two clients). A pty moves bytes as fast
as the kernel copies them, at whatever baud the client sets: pacing is the UART model's job.

The master is read only when epoll says input is there (Linux): the server looks for host
bytes every servo period, and a pty read that finds none costs several times an epoll look (the
tty layer's locks and buffer flush, then an exception); epoll answers from its ready list.
"""

from __future__ import annotations

import contextlib
import errno
import os
import select
import tty

from .errors import ServePortError


class PtyPort:
    """The master side of a pty pair; :attr:`address` is the slave's path (e.g. /dev/pts/7)."""

    def __init__(self) -> None:
        try:
            self._master, self._slave = os.openpty()
        except OSError as exc:
            raise ServePortError(f"cannot open a pty pair: {exc}") from exc
        self._input: select.epoll | None = None
        try:
            tty.setraw(self._slave)
            os.set_blocking(self._master, False)
            self.address = os.ttyname(self._slave)
            if hasattr(select, "epoll"):
                self._input = select.epoll()
                self._input.register(self._master, select.EPOLLIN)
        except OSError as exc:
            self.close()
            raise ServePortError(f"cannot set up the pty: {exc}") from exc

    @property
    def connected(self) -> bool:
        return True  # a pty cannot tell whether a client has the slave open

    def data_fileno(self) -> int | None:
        return self._master

    def listen_fileno(self) -> int | None:
        return None

    def accept(self) -> bool:
        return False

    def read(self, max_bytes: int) -> bytes:
        waiting = self._input
        try:
            if waiting is not None and not waiting.poll(0):
                return b""
            return os.read(self._master, max_bytes)
        except BlockingIOError:
            return b""
        except OSError as exc:
            if exc.errno == errno.EIO:  # no slave descriptor open: cannot happen while we hold one
                return b""
            raise ServePortError(f"pty read: {exc}") from exc
        except ValueError as exc:  # the epoll object was closed under us (close())
            raise ServePortError(f"pty read: {exc}") from exc

    def write(self, data: bytes | bytearray | memoryview) -> int:
        try:
            return os.write(self._master, data)
        except BlockingIOError:
            return 0
        except OSError as exc:
            if exc.errno == errno.EIO:
                return 0
            raise ServePortError(f"pty write: {exc}") from exc

    def drop_client(self) -> None:
        pass

    def close(self) -> None:
        if self._input is not None:
            self._input.close()
            self._input = None
        for name in ("_master", "_slave"):
            fd = getattr(self, name, None)
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
                setattr(self, name, None)
