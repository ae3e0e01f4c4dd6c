"""A recorder killed with SIGKILL loses at most about the last second; recover fixes the file.

Also: SIGTERM and Ctrl-C (SIGINT) still finish the file.
"""

from __future__ import annotations

import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest
from gs_helpers import GS, ctrl_c_reaches_the_child, subprocess_env
from mcap.reader import make_reader
from mcap.records import Message

import firmware_emulator.server as server_mod
from groundstation.recording import Recording, recover
from groundstation.recording.reader import StreamScan


def _span_on_disk(path: Path) -> float:
    """Seconds of messages the file holds in complete chunks right now."""
    if not path.exists():
        return 0.0
    first = last = None
    for rec in StreamScan(path).records():
        if isinstance(rec, Message):
            first = rec.log_time if first is None else first
            last = rec.log_time
    return 0.0 if first is None else (last - first) / 1e9


def _wait_until(predicate, timeout: float) -> bool:
    """Re-check ``predicate`` until true or timeout (each check reads the file)."""
    tick = threading.Event()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        tick.wait(0.05)
    return predicate()


def _start_recorder(port: str, path: Path) -> subprocess.Popen[str]:
    return subprocess.Popen([GS, "record", str(path), "--duration", "60", "--port", port],
                            env=subprocess_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=ctrl_c_reaches_the_child)


@pytest.mark.slow
def test_sigkill_loses_at_most_about_a_second_and_recover_fixes_it(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    with server_mod.EmulatorServer(speedup=1) as srv:
        proc = _start_recorder(srv.address, path)
        try:
            assert _wait_until(lambda: _span_on_disk(path) >= 2.0, 20.0), proc.stderr
            # let it run on (into a new, unflushed second), then kill it without warning
            t_start = time.time_ns()
            assert _wait_until(lambda: time.time_ns() - t_start > 0.6e9, 2.0)
            killed_at = time.time_ns()
            proc.kill()
            proc.wait(5)
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == -signal.SIGKILL
    broken = Recording(path)
    assert not broken.complete  # no summary, no footer
    # the indexed reader gives up on it (mcap raises one of several errors here)
    with open(path, "rb") as f, pytest.raises(Exception):  # noqa: B017, PT011
        make_reader(f).get_summary()
    fixed = tmp_path / "fixed.mcap"
    report = recover(path, fixed)
    assert report.messages > 100 and report.reason
    with open(fixed, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == report.messages
        last = max(m.log_time for _, _, m in reader.iter_messages())
    lost_s = (killed_at - last) / 1e9
    # flushed once a second: at most about the last second is gone (plus a late flush thread)
    assert lost_s < 2.5
    topics = Recording(fixed).info().counts
    assert topics["/device/telemetry"] > 100 and topics["/raw/rx"] > 100
    assert "session" in Recording(fixed).metadata()


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_sigterm_and_ctrl_c_still_finish_the_file(tmp_path: Path, sig: signal.Signals) -> None:
    path = tmp_path / f"stopped_{sig.name}.mcap"
    with server_mod.EmulatorServer(speedup=1) as srv:
        proc = _start_recorder(srv.address, path)
        try:
            assert _wait_until(lambda: _span_on_disk(path) > 0.0, 20.0)
            proc.send_signal(sig)
            proc.wait(10)
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode in (130, 128 + sig)
    rec = Recording(path)
    assert rec.complete
    assert rec.info().counts["/device/telemetry"] > 0
