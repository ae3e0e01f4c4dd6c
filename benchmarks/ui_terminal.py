"""The UI as users run it: ``groundstation`` in a real terminal, a pty that something reads.

The ground station's terminal UI runs as its own process on the slave side of a pty of the
given size (TERM=xterm-256color), with the embedded emulator (its own child process, real
time, TELEMETRY 100 Hz). This process is the terminal: a thread reads everything the UI writes
as fast as it comes (as tmux or a terminal emulator does), and while the harness waits for a
state it feeds the bytes to a VT emulator (pyte) to read the screen. Keys are written to the
pty as a terminal sends them. CPU is the UI process's own user + system time from
/proc/PID/stat (all its threads; the emulator is another process and not counted) over
windows of wall time, with the robot idle on the dashboard and then driving a straight.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import signal
import struct
import subprocess
import sys
import tempfile
import termios
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarks.timing import progress


def _process_cpu_s(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` (all its threads)."""
    with open(f"/proc/{pid}/stat", encoding="ascii") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _die_with_parent() -> None:
    """In the child: SIGTERM when the benchmark dies (an area timeout must not leave a UI)."""
    import ctypes

    pr_set_pdeathsig = 1
    ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGTERM)


class Terminal:
    """A pty of ``cols`` x ``rows`` running the ground-station UI, read continuously."""

    def __init__(self, cols: int, rows: int, cwd: Path, profile: Path | None = None) -> None:
        import pyte

        self.cols, self.rows = cols, rows
        self._screen = pyte.Screen(cols, rows)
        self._stream = pyte.ByteStream(self._screen)
        self._lock = threading.Lock()
        self._render = True  # feed the VT emulator (off inside CPU windows: only drain)
        self.bytes_read = 0
        master, slave = os.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, 0, 0))
        env = {**os.environ, "TERM": "xterm-256color", "COLORTERM": "truecolor",
               "COLUMNS": str(cols), "LINES": str(rows)}
        env.pop("TEXTUAL", None)  # no devtools
        # (profile: the UI's main thread under cProfile, written when it quits)
        prof = [] if profile is None else (
            ["-m", "pyinstrument", "-r", "text", "--show-all", "-o", str(profile)]
            if os.environ.get("BENCH_PYINSTRUMENT") else ["-m", "cProfile", "-o", str(profile)])
        self.proc = subprocess.Popen(
            [sys.executable, *prof, "-m", "groundstation.cli.main"],
            stdin=slave, stdout=slave, stderr=slave, cwd=cwd, env=env, start_new_session=True,
            close_fds=True, preexec_fn=_die_with_parent)
        os.close(slave)
        self._master = master
        self._reader = threading.Thread(target=self._read, name="bench-terminal", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        while True:
            try:
                data = os.read(self._master, 65536)
            except OSError:
                return  # EIO: the UI closed its side
            if not data:
                return
            self.bytes_read += len(data)
            if self._render:
                with self._lock:
                    self._stream.feed(data)

    def render(self, on: bool) -> None:
        """Feed the VT emulator (True) or only drain the pty (False)."""
        self._render = on  # (the screen misses what came meanwhile; the UI redraws it soon)

    def text(self) -> str:
        with self._lock:
            return "\n".join(self._screen.display)

    def press(self, *keys: str) -> None:
        """Write keys as a terminal sends them (text as is; a few named keys as escapes)."""
        named = {"tab": b"\t", "enter": b"\r", "escape": b"\x1b", "backspace": b"\x7f",
                 "f2": b"\x1bOQ", "f5": b"\x1b[15~", "ctrl+q": b"\x11"}
        for key in keys:
            os.write(self._master, named.get(key, key.encode()))
            time.sleep(0.05)  # key spacing of a fast typist, not synchronisation

    def wait_for(self, predicate: Callable[[str], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not predicate(self.text()):
            if self.proc.poll() is not None:
                raise RuntimeError(f"the UI exited ({self.proc.returncode}) waiting for {what}")
            if time.monotonic() > deadline:
                raise TimeoutError(f"timed out after {timeout:g} s waiting for {what}; screen:"
                                   f"\n{self.text()}")
            time.sleep(0.1)

    def cpu_window(self, seconds: float) -> dict[str, float]:
        """CPU seconds per wall second of the UI process over ``seconds``, draining only."""
        self.render(False)
        b0 = self.bytes_read
        c0, t0 = _process_cpu_s(self.proc.pid), time.perf_counter()
        time.sleep(seconds)  # a measurement window: the UI runs meanwhile
        c1, t1 = _process_cpu_s(self.proc.pid), time.perf_counter()
        self.render(True)
        dt = t1 - t0
        return {"cpu_s_per_s": (c1 - c0) / dt, "window_s": dt,
                "terminal_bytes_per_s": (self.bytes_read - b0) / dt}

    def close(self) -> None:
        if self.proc.poll() is None:
            with contextlib.suppress(OSError):
                self.press("ctrl+q")
            try:
                self.proc.wait(30)  # (a profiler writes its report on the way out)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGTERM)
                try:
                    self.proc.wait(5)
                except subprocess.TimeoutExpired:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                    self.proc.wait(5)
        with contextlib.suppress(OSError):
            os.close(self._master)
        self._reader.join(2)


def session(cols: int, rows: int, windows: int, window_s: float,
            drive: bool, profile: Path | None = None) -> dict[str, Any]:
    """CPU windows at one terminal size: idle on the dashboard, then (``drive``) a straight."""
    out: dict[str, Any] = {"size": f"{cols}x{rows}"}
    with tempfile.TemporaryDirectory(prefix="bench-ui-term-") as tmp:
        term = Terminal(cols, rows, Path(tmp), profile)
        try:
            term.wait_for(lambda s: " cal" in s or "UNCAL" in s, 60, "the device state")
            time.sleep(1.0)  # plots filled with a second of telemetry
            progress(f"ui terminal {cols}x{rows}: idle, {windows} windows of {window_s:g} s")
            out["idle"] = [term.cpu_window(window_s) for _ in range(windows)]
            if drive:
                try:
                    term.press("c")
                    term.wait_for(lambda s: "CALIBRATING" in s, 30, "calibration start")
                    term.wait_for(lambda s: "IDLE" in s and " cal" in s, 30, "calibrated")
                    term.press("tab", *"20", "tab", *"0.3", "enter", "escape")
                    term.wait_for(lambda s: "STRAIGHT" in s, 30, "moving")
                except TimeoutError as exc:  # (a form that does not fit a small terminal)
                    out["moving_error"] = str(exc).splitlines()[0]
                else:
                    time.sleep(1.0)  # past the ramp
                    progress(f"ui terminal {cols}x{rows}: driving, {windows} windows")
                    out["moving"] = [term.cpu_window(window_s) for _ in range(windows)]
                    term.press("s")
        finally:
            term.close()
    return out


__all__ = ["Terminal", "session"]
