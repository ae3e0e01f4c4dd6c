"""The embedded emulator: start ``python -m firmware_emulator`` on a pty and connect to it.

Process contract (see the emulator's CLI): the first line on stdout is the pty slave path (or a
``socket://`` URL with ``--tcp``); the process serves until SIGTERM and exits 0. We read that
line with a timeout, keep draining stdout so the child never blocks on a full pipe, keep its
stderr in a temporary file to quote it if it dies, and terminate it on close.
"""

from __future__ import annotations

import os
import selectors
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from collections.abc import Sequence

from groundstation.errors import EmbeddedEmulatorError
from groundstation.link.transport import DEFAULT_BAUD, SerialTransport

START_TIMEOUT_S = 15.0
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """Linux: SIGTERM the emulator if the ground station dies (even by SIGKILL)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def format_speedup(speedup: float | str) -> str:
    if isinstance(speedup, str):
        return speedup
    return f"{speedup:g}"


class EmbeddedEmulator:
    """A child emulator process; :meth:`start` returns the port to open."""

    def __init__(self, *, speedup: float | str = 1, seed: int = 0, baud: int = DEFAULT_BAUD,
                 extra_args: Sequence[str] = (), python: str = sys.executable,
                 start_timeout: float = START_TIMEOUT_S) -> None:
        self.speedup = speedup
        self.seed = seed
        self.baud = baud
        self.extra_args = list(extra_args)
        self.python = python
        self.start_timeout = start_timeout
        self.proc: subprocess.Popen[bytes] | None = None
        self.port: str | None = None
        self._stderr = None
        self._stdout_tail: deque[bytes] = deque(maxlen=50)

    @property
    def argv(self) -> list[str]:
        return [self.python, "-m", "firmware_emulator", "--speedup",
                format_speedup(self.speedup), "--seed", str(self.seed), "--baud",
                str(self.baud), *self.extra_args]

    def metadata(self) -> dict[str, str]:
        """What a recording should say about this emulator."""
        return {"argv": " ".join(self.argv[1:]), "speedup": format_speedup(self.speedup),
                "seed": str(self.seed), "baud": str(self.baud),
                "extra_args": " ".join(self.extra_args)}

    def start(self) -> str:
        self._stderr = tempfile.TemporaryFile()  # noqa: SIM115 - closed in stop()
        try:
            # own session: a terminal's Ctrl-C reaches only us, and we stop the child in order.
            # The death signal follows the forking *thread*, so only from the main thread (a UI
            # worker thread that opened the link may end long before the session does).
            tie = (sys.platform.startswith("linux")
                   and threading.current_thread() is threading.main_thread())
            self.proc = subprocess.Popen(self.argv, stdin=subprocess.DEVNULL,
                                         stdout=subprocess.PIPE, stderr=self._stderr,
                                         bufsize=0, start_new_session=True,
                                         preexec_fn=_die_with_parent if tie else None)
        except OSError as exc:
            msg = f"cannot start the emulator ({self.argv[0]}): {exc}"
            raise EmbeddedEmulatorError(msg) from None
        line = self._first_line()
        self.port = line
        threading.Thread(target=self._drain, name="gs-emulator-stdout", daemon=True).start()
        return line

    def _first_line(self) -> str:
        assert self.proc is not None and self.proc.stdout is not None
        out = self.proc.stdout
        buf = b""
        deadline = time.monotonic() + self.start_timeout
        with selectors.DefaultSelector() as sel:
            sel.register(out, selectors.EVENT_READ)
            while b"\n" not in buf:
                left = deadline - time.monotonic()
                if left <= 0:
                    self.stop()
                    raise EmbeddedEmulatorError(f"emulator printed no port within "
                                        f"{self.start_timeout:g} s{self._stderr_tail()}")
                if not sel.select(left):
                    continue
                chunk = os.read(out.fileno(), 4096)
                if not chunk:
                    code = self.proc.wait(timeout=5)
                    raise EmbeddedEmulatorError(f"emulator exited with status {code} before "
                                                f"printing its port{self._stderr_tail()}")
                buf += chunk
        line, _, rest = buf.partition(b"\n")
        if rest:
            self._stdout_tail.append(rest)
        path = line.decode("utf-8", "replace").strip()
        if not path:
            self.stop()
            raise EmbeddedEmulatorError("emulator printed an empty first line"
                                        + self._stderr_tail())
        return path

    def _drain(self) -> None:
        proc = self.proc
        if proc is None or proc.stdout is None:
            return
        try:
            while True:
                chunk = proc.stdout.read(4096)
                if not chunk:
                    return
                self._stdout_tail.append(chunk)
        except (OSError, ValueError):
            return

    def _stderr_tail(self) -> str:
        if self._stderr is None:
            return ""
        try:
            self._stderr.seek(0)
            lines = self._stderr.read().decode("utf-8", "replace").strip().splitlines()
        except (OSError, ValueError):
            return ""
        return f": {lines[-1]}" if lines else ""

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout: float = 5.0) -> int | None:
        """SIGTERM, then SIGKILL after ``timeout``; returns the exit status."""
        proc = self.proc
        if proc is None:
            return None
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout)
        if proc.stdout is not None:
            proc.stdout.close()
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None
        return proc.returncode


class EmbeddedTransport(SerialTransport):
    """A :class:`SerialTransport` to a child emulator that it starts on open and stops on close."""

    def __init__(self, emulator: EmbeddedEmulator, baudrate: int = DEFAULT_BAUD) -> None:
        super().__init__("embedded emulator", baudrate)
        self.emulator = emulator

    def open(self) -> None:
        port = self.emulator.start()
        self.name = port
        try:
            super().open()
        except BaseException:
            self.emulator.stop()
            raise

    def close(self) -> None:
        super().close()
        self.emulator.stop()
