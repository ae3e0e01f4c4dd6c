"""The firmware-emulator process contract: first stdout line, signals, exit codes, --help."""

from __future__ import annotations

import ctypes
import os
import queue
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator

import pytest

from firmware_emulator.cli import build_parser
from protocol import DeviceStatus, Heartbeat

CMD = [sys.executable, "-m", "firmware_emulator"]


class Proc:
    """The emulator as a child process, its stderr lines collected by a thread."""

    def __init__(self, *args: str) -> None:
        self.p = subprocess.Popen([*CMD, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True)
        self.lines: queue.Queue[str] = queue.Queue()
        self.stderr: list[str] = []
        threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self) -> None:
        assert self.p.stderr is not None
        for line in self.p.stderr:
            self.stderr.append(line)
            self.lines.put(line)

    def first_line(self) -> str:
        assert self.p.stdout is not None
        return self.p.stdout.readline().strip()

    def wait_stderr(self, text: str, timeout: float = 10.0) -> bool:
        return self.wait_count(text, 1, timeout)

    def wait_count(self, text: str, n: int, timeout: float = 10.0) -> bool:
        """Wait until ``n`` stderr lines contain ``text``."""
        while sum(text in line for line in self.stderr) < n:
            try:
                self.lines.get(timeout=timeout)
            except queue.Empty:
                return False
        return True

    def stop(self, sig: int = signal.SIGTERM) -> int:
        if self.p.poll() is None:
            self.p.send_signal(sig)
        return self.p.wait(timeout=10)


@pytest.fixture
def proc() -> Iterator[type[Proc]]:
    procs: list[Proc] = []

    def make(*args: str) -> Proc:
        pr = Proc(*args)
        procs.append(pr)
        return pr

    yield make
    for pr in procs:
        if pr.p.poll() is None:
            pr.p.kill()
            pr.p.wait(timeout=10)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_first_line_is_the_pty_and_a_signal_exits_0(proc, make_host, sig: int) -> None:
    pr = proc("--speedup", "10", "--seed", "3")
    path = pr.first_line()
    assert path.startswith("/dev/") and os.path.exists(path)
    host = make_host(path)
    info = host.handshake()
    assert info.firmware_name
    host.close()
    assert pr.stop(sig) == 0
    assert pr.wait_stderr("stopped: device time")  # the exit summary, on stderr


def test_tcp_prints_the_socket_url(proc, make_host) -> None:
    pr = proc("--tcp", "0", "-q")
    url = pr.first_line()
    assert url.startswith("socket://127.0.0.1:")
    host = make_host(url)
    host.handshake()
    host.close()
    assert pr.stop() == 0


def _device_time_in(line: str) -> int:
    return round(float(line.split("at device time ")[1].split(" s")[0]) * 1000)


@pytest.mark.slow
def test_sigusr1_toggles_a_cut_link(proc, make_host) -> None:
    pr = proc("--speedup", "max")
    host = make_host(pr.first_line())
    host.handshake()
    pr.p.send_signal(signal.SIGUSR1)
    assert pr.wait_stderr("link cut by SIGUSR1")
    assert pr.wait_stderr("lockstep released")  # the host's frames no longer reach the device
    pr.p.send_signal(signal.SIGUSR1)
    assert pr.wait_stderr("link restored by SIGUSR1")
    cut = _device_time_in(next(x for x in pr.stderr if "cut by SIGUSR1" in x))
    restored = _device_time_in(next(x for x in pr.stderr if "restored by SIGUSR1" in x))
    assert restored > cut
    assert host.wait_msg(Heartbeat, lambda m: m.time_ms >= restored, timeout=10) is not None
    # Nothing sent during the cut got through. The logged times are read by the main thread
    # while the clock runs on, hence the margins.
    assert not [m for m in host.msgs(Heartbeat) if cut + 300 <= m.time_ms < restored - 300]
    host.close()
    assert pr.stop() == 0
    assert pr.wait_stderr("lost to cuts")


def _tgkill(pid: int, tid: int, sig: int) -> None:
    """Send ``sig`` to one thread of another process (glibc's tgkill)."""
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.tgkill(pid, tid, sig) != 0:
        raise OSError(ctypes.get_errno(), f"tgkill({pid}, {tid}, {sig})")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="tgkill and /proc are Linux's")
def test_a_signal_taken_by_any_thread_is_handled(proc, make_host) -> None:
    # The kernel hands a process signal to any thread that does not block it, e.g. numpy's
    # OpenBLAS worker: SIGUSR1 there once killed the emulator by its default action.
    pr = proc("--speedup", "10")
    host = make_host(pr.first_line())
    host.handshake()
    tids = sorted(int(t) for t in os.listdir(f"/proc/{pr.p.pid}/task"))
    assert len(tids) >= 2
    for n, tid in enumerate(tids, start=1):
        _tgkill(pr.p.pid, tid, signal.SIGUSR1)
        assert pr.wait_count("by SIGUSR1", n), f"thread {tid} took SIGUSR1, nothing logged"
        last = [line for line in pr.stderr if "by SIGUSR1" in line][-1]
        assert ("cut by" if n % 2 else "restored by") in last
    host.close()
    _tgkill(pr.p.pid, tids[-1], signal.SIGTERM)  # not the main thread
    assert pr.p.wait(timeout=10) == 0


@pytest.mark.slow
def test_scheduled_cut_trips_the_failsafe(proc, make_host) -> None:
    # The device's clock is held at 0 until the host's first frame (SPEC section 7), and then
    # runs at most 100 ms ahead of what the host has seen, so the handshake comes long before
    # a cut at 10 s. Under lockstep "max" is only as fast as the host echoes: a loaded machine
    # (six of these at once on two cores) ran 1.6x real time, so a cut late in device time
    # (it was at 60 s) did not end within the wait.
    pr = proc("--speedup", "max", "--fault-cut-at", "10", "--fault-cut-for", "1.5")
    host = make_host(pr.first_line())
    host.handshake()
    assert host.seen_ms is not None and host.seen_ms < 10_000, "handshake after the cut began"
    after = host.wait_msg(DeviceStatus, lambda m: m.time_ms >= 11_500 and m.failsafe_events >= 1,
                          timeout=60)
    assert after is not None
    assert not [m for m in host.msgs(Heartbeat) if 10_000 <= m.time_ms < 11_400]
    host.close()
    assert pr.stop() == 0


@pytest.mark.slow
def test_faults_are_logged_at_exit(proc, make_host) -> None:
    pr = proc("--speedup", "max", "--fault-drop", "0.01", "--fault-dir", "to-host",
              "--fault-seed", "5")
    host = make_host(pr.first_line())
    host.handshake()
    assert host.wait_msg(Heartbeat, lambda m: m.time_ms >= 3000, timeout=20) is not None
    host.close()
    assert pr.stop() == 0
    summary = next(line for line in pr.stderr if "stopped: device time" in line)
    dropped = int(summary.split("to-host: ")[1].split(" dropped")[0].split(", ")[1])
    assert dropped > 0


@pytest.mark.parametrize("args", [
    ["--baud", "fast"], ["--speedup", "0"], ["--fault-drop", "1.5"], ["--tcp", "70000"],
    ["--fault-cut-for", "-1"], ["--no-such-option"], ["--fault-dir", "up"],
])
def test_bad_arguments_exit_2_with_usage(args: list[str],
                                         capsys: pytest.CaptureFixture[str]) -> None:
    # the emulator's own parser in this process: each is refused while parsing, before
    # anything starts, and the exit status is its SystemExit's (a child interpreter apiece
    # cost more than all else here; the other tests of this file start the process)
    with pytest.raises(SystemExit) as exit_:
        build_parser().parse_args(args)
    assert exit_.value.code == 2
    out, err = capsys.readouterr()
    assert err.startswith("usage: firmware-emulator")
    assert out == ""


def test_cut_for_without_cut_at_exits_2() -> None:
    r = subprocess.run([*CMD, "--fault-cut-for", "1"], capture_output=True, text=True,
                       timeout=30)
    assert r.returncode == 2 and "cut-for needs cut-at" in r.stderr


def test_help_documents_every_option_with_units_and_defaults() -> None:
    r = subprocess.run([*CMD, "--help"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0
    text = " ".join(r.stdout.split())
    for option, unit in [("--baud", "bit/s"), ("--speedup", "max"), ("--seed", "default"),
                         ("--telemetry-rate", "Hz"), ("--tcp", "127.0.0.1"),
                         ("--isr-interval-us", "microseconds"), ("--fault-drop", "probability"),
                         ("--fault-flip", "probability"), ("--fault-dup", "probability"),
                         ("--fault-delay-ms", "ms"), ("--fault-seed", "default"),
                         ("--fault-cut-at", "seconds"), ("--fault-cut-for", "seconds"),
                         ("--quiet", "warnings"), ("--no-gyro", "gyro")]:
        assert option in text, option
        assert unit in text, unit


def test_simulate_is_mounted() -> None:
    r = subprocess.run([*CMD, "simulate", "--help"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0 and "straight" in r.stdout
