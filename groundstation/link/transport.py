"""Byte transports: a small base class, a pyserial implementation and an in-memory pair.

Like python-can's bus classes, a :class:`Transport` only moves bytes; framing lives in the
protocol decoder and threading in :mod:`groundstation.link.reader`. :class:`SerialTransport`
opens anything pyserial's ``serial_for_url`` understands: a device path (``/dev/ttyUSB0``, a pty
slave), ``socket://host:port``, ``loop://``. :class:`MemoryTransport` pairs are for tests.
"""

from __future__ import annotations

import errno
import os
import random
import select
import threading
from abc import ABC, abstractmethod

import serial

from groundstation.errors import LinkClosed, PortError, PortInUse

DEFAULT_BAUD = 115200
#: How long one read waits for the first byte; bounds how fast the reader thread notices close().
READ_POLL_S = 0.05


class Transport(ABC):
    """A bidirectional byte stream to the device."""

    #: What the operator calls the port (a path or URL), used in every error message.
    name: str = "?"

    @abstractmethod
    def open(self) -> None:
        """Open the port; :class:`PortError` names the port and the reason when it cannot."""

    @abstractmethod
    def close(self) -> None:
        """Close the port. Idempotent; a blocked :meth:`read` returns soon after."""

    @property
    @abstractmethod
    def is_open(self) -> bool: ...

    @abstractmethod
    def read(self) -> bytes:
        """Whatever bytes are waiting (at least one), or ``b""`` after a short poll timeout."""

    @abstractmethod
    def write(self, data: bytes) -> None:
        """Send ``data`` completely."""

    def discard_input(self) -> None:  # noqa: B027 - optional hook, a no-op by default
        """Drop received bytes not read yet (the handshake starts from a clean buffer)."""

    def __enter__(self) -> Transport:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


def _os_reason(exc: BaseException, port: str) -> str:
    """The operator-facing reason inside a pyserial exception ("No such file or directory")."""
    errno = getattr(exc, "errno", None)
    if isinstance(errno, int) and errno > 0:
        return os.strerror(errno)
    text = str(exc)
    for prefix in (f"could not open port {port}: ", f"Could not open port {port}: "):
        if text.startswith(prefix):
            text = text[len(prefix):]
    return text or type(exc).__name__


def port_holder(path: str) -> str | None:
    """Who holds the exclusive lock on ``path``: "pid 123 (groundstation run ...)", if known.

    pyserial's ``exclusive=True`` takes a flock(2), and Linux lists every flock in /proc/locks
    with the holder's pid and the file's device and inode; elsewhere this returns ``None``.
    """
    try:
        st = os.stat(path)
        with open("/proc/locks", encoding="ascii", errors="replace") as f:
            locks = f.read().splitlines()
    except OSError:
        return None
    key = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    for line in locks:
        fields = line.split()
        if len(fields) >= 6 and fields[1] == "FLOCK" and fields[5] == key:
            pid = fields[4]
            try:
                with open(f"/proc/{pid}/cmdline", "rb") as f:
                    argv = f.read().split(b"\0")
            except OSError:
                return f"pid {pid}"
            words = [a.decode(errors="replace") for a in argv if a]
            if len(words) > 2 and words[1] == "-m":  # python -m groundstation.cli.main ...
                words = [words[2].split(".")[0], *words[3:]]
            elif words:
                words[0] = os.path.basename(words[0])
            text = " ".join(words)
            return f"pid {pid} ({text[:60]}{'...' if len(text) > 60 else ''})"
    return None


class SerialTransport(Transport):
    """A pyserial port: a device path or any ``serial_for_url`` URL, 8N1 at ``baudrate``."""

    def __init__(self, port: str, baudrate: int = DEFAULT_BAUD, *,
                 write_timeout: float = 2.0) -> None:
        self.name = port
        self.baudrate = baudrate
        self.write_timeout = write_timeout
        self._ser: serial.SerialBase | None = None

    def open(self) -> None:
        try:
            # exclusive: a second ground station on the same port is refused instead of
            # sharing it and starving this one of bytes mid-move (POSIX flock; ignored by URLs)
            self._ser = serial.serial_for_url(self.name, baudrate=self.baudrate,
                                              timeout=READ_POLL_S,
                                              write_timeout=self.write_timeout, exclusive=True)
        except (serial.SerialException, OSError, ValueError) as exc:
            if getattr(exc, "errno", None) == errno.EAGAIN and "lock" in str(exc):
                raise PortInUse(self.name, port_holder(self.name)) from None
            raise PortError(self.name, _os_reason(exc, self.name)) from None

    def close(self) -> None:
        ser, self._ser = self._ser, None
        if ser is not None:
            try:
                cancel = getattr(ser, "cancel_read", None)
                if cancel is not None:
                    cancel()  # wake a reader blocked in select() before the fd goes away
                ser.close()
            except (serial.SerialException, OSError):  # pragma: no cover - closing a dead port
                pass

    @property
    def is_open(self) -> bool:
        return self._ser is not None and self._ser.is_open

    def read(self) -> bytes:
        ser = self._ser
        if ser is None:
            raise LinkClosed(f"{self.name}: port closed")
        try:
            if isinstance(ser, serial.Serial) and getattr(ser, "pipe_abort_read_r", None):
                return self._read_posix(ser)
            # like serial.threaded.ReaderThread: block for one byte, then take all that waits
            data = ser.read(max(1, ser.in_waiting))
            if data:
                more = ser.in_waiting
                if more:
                    data += ser.read(more)
            return data
        except (serial.SerialException, OSError, TypeError, ValueError, AttributeError) as exc:
            # TypeError/ValueError/AttributeError: the fd vanished under a concurrent close()
            if self._ser is None:
                raise LinkClosed(f"{self.name}: port closed") from None
            raise PortError(self.name, _os_reason(exc, self.name)) from None

    @staticmethod
    def _read_posix(ser: serial.Serial) -> bytes:
        """A POSIX port (a device, a pty): one select and one read of all that waits.

        pyserial's read(1), in_waiting and read(n) cost three system calls and two selects per
        chunk, and the emulator's UART delivers a chunk per FIFO of 16 bytes: that was most of
        the reader thread's CPU (issue 17). The same wake-up on cancel_read, the same error
        when a port that selects readable returns nothing (the device went away).
        """
        abort = ser.pipe_abort_read_r
        ready, _, _ = select.select([ser.fd, abort], [], [], READ_POLL_S)
        if abort in ready:
            os.read(abort, 1000)
            return b""
        if not ready:
            return b""
        data = os.read(ser.fd, 65536)
        if not data:
            raise serial.SerialException("device reports readiness to read but returned no "
                                         "data (device disconnected or multiple access on "
                                         "port?)")
        return data

    def write(self, data: bytes) -> None:
        ser = self._ser
        if ser is None:
            raise LinkClosed(f"{self.name}: port closed")
        try:
            ser.write(data)
        except serial.SerialTimeoutException:
            raise PortError(self.name, "write timed out (device not reading?)") from None
        except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
            if self._ser is None:
                raise LinkClosed(f"{self.name}: port closed") from None
            raise PortError(self.name, _os_reason(exc, self.name)) from None

    def discard_input(self) -> None:
        if self._ser is not None:
            self._ser.reset_input_buffer()


class _Pipe:
    """One direction of a :class:`MemoryTransport` pair."""

    def __init__(self) -> None:
        self.buf = bytearray()
        self.cond = threading.Condition()
        self.closed = False


class MemoryTransport(Transport):
    """One end of an in-memory byte pipe pair; see :meth:`pair`.

    ``drop`` (with ``seed``) drops whole written frames with that probability, to emulate a lossy
    link deterministically: data is cut at 0x00 delimiters and each frame is kept or dropped.
    """

    def __init__(self, rx: _Pipe, tx: _Pipe, name: str = "memory://", *,
                 drop: float = 0.0, seed: int = 0) -> None:
        self.name = name
        self._rx = rx
        self._tx = tx
        self._open = False
        self.drop = drop
        self._rng = random.Random(seed)
        self._partial = bytearray()
        self.dropped_frames = 0

    @classmethod
    def pair(cls, *, drop_a: float = 0.0, drop_b: float = 0.0,
             seed: int = 0) -> tuple[MemoryTransport, MemoryTransport]:
        """Two connected ends; ``drop_a`` applies to what end A writes, ``drop_b`` to end B."""
        ab, ba = _Pipe(), _Pipe()
        return (cls(ba, ab, "memory://a", drop=drop_a, seed=seed),
                cls(ab, ba, "memory://b", drop=drop_b, seed=seed + 1))

    def open(self) -> None:
        self._open = True

    def close(self) -> None:
        self._open = False
        for pipe in (self._rx, self._tx):
            with pipe.cond:
                pipe.closed = True
                pipe.cond.notify_all()

    @property
    def is_open(self) -> bool:
        return self._open

    def read(self, timeout: float = READ_POLL_S) -> bytes:
        pipe = self._rx
        with pipe.cond:
            if not pipe.buf and not pipe.closed:
                pipe.cond.wait(timeout)
            if not self._open:
                raise LinkClosed(f"{self.name}: closed")
            data = bytes(pipe.buf)
            pipe.buf.clear()
            return data

    def write(self, data: bytes) -> None:
        if not self._open:
            raise LinkClosed(f"{self.name}: closed")
        if self.drop > 0.0:
            data = self._lossy(data)
        pipe = self._tx
        with pipe.cond:
            if pipe.closed:
                raise LinkClosed(f"{self.name}: peer closed")
            pipe.buf += data
            pipe.cond.notify_all()

    def _lossy(self, data: bytes) -> bytes:
        self._partial += data
        *frames, tail = bytes(self._partial).split(b"\x00")
        self._partial = bytearray(tail)
        kept = []
        for frame in frames:
            if frame and self._rng.random() < self.drop:
                self.dropped_frames += 1
                continue
            kept.append(frame + b"\x00")
        return b"".join(kept)

    def discard_input(self) -> None:
        with self._rx.cond:
            self._rx.buf.clear()
