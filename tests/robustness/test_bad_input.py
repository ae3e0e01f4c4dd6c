"""Bad input everywhere gives a clear message and loses no recorded data."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from run_once import built_once

from groundstation.cli.main import main
from groundstation.recording.reader import Recording

GS = [sys.executable, "-m", "groundstation.cli.main"]


def gs(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*GS, *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A recorded 1 m run, made once per run (by the first xdist worker that asks): the tests
    only read it."""

    def record(out: Path) -> dict[str, str]:
        path = out / "s.mcap"
        res = gs("run", "straight", "--distance", "1", "--speed", "0.4", "--speedup", "max",
                 "--record", str(path))
        assert res.returncode == 0, res.stderr
        return {"path": str(path)}

    return Path(built_once(tmp_path_factory, "bad_input_recording", record)["path"])


@pytest.mark.parametrize("content", [b"", b"not an mcap file at all\n" * 50])
@pytest.mark.parametrize("command", ["info", "replay", "export", "recover"])
def test_non_mcap_files_are_refused_clearly(tmp_path: Path, command: str, content: bytes,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    # the command's main() in this process (an exception escaping it fails the test), not a
    # child: eight interpreters starting cost more than all else in this test (the process
    # entry point has its own tests, gs() below and tests/groundstation/test_gs_cli.py)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(content)
    extra = {"export": ["--csv", str(tmp_path / "csv")], "recover": [str(tmp_path / "o.mcap")],
             "replay": ["--speed", "max"], "info": []}[command]
    assert main([command, str(bad), *extra]) == 1
    err = capsys.readouterr().err
    assert str(bad) in err and ("not an MCAP file" in err or "empty file" in err)
    assert "Traceback" not in err


@pytest.mark.slow
def test_damaged_chunk_is_skipped_with_a_warning_and_recoverable(recording: Path,
                                                                 tmp_path: Path) -> None:
    total = Recording(recording).info().message_count
    data = bytearray(recording.read_bytes())
    # a few flipped bytes inside one chunk's compressed data (the middle chunk, found from the
    # file's own index): random places could hit several chunks, or more than half of the
    # messages when the chunks are few, which depends on how fast the session ran
    with recording.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) >= 3
    mid = summary.chunk_indexes[len(summary.chunk_indexes) // 2]
    at = mid.chunk_start_offset + mid.chunk_length // 2
    for k in range(3):
        data[at + 5 * k] ^= 0xFF
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))

    res = gs("replay", str(damaged), "--speed", "max", "--quiet")
    assert res.returncode == 0, res.stderr
    assert "warning" in res.stderr and "damaged" in res.stderr
    assert "replayed" in res.stdout

    out = tmp_path / "fixed.mcap"
    res = gs("recover", str(damaged), str(out))
    assert res.returncode == 0, res.stderr
    fixed = Recording(out)
    assert fixed.complete
    kept = fixed.info().message_count
    assert 0.5 * total < kept < total  # every intact chunk kept, only the damaged ones lost
    assert Recording(recording).info().message_count == total  # the original is untouched


@pytest.mark.slow
def test_bad_parameter_values(tmp_path: Path) -> None:
    res = gs("--speedup", "max", "params", "set", "kp", "lots")
    assert res.returncode == 2 and "usage:" in res.stderr
    res = gs("--speedup", "max", "params", "set", "no_such_param", "1")
    assert res.returncode == 1 and "no_such_param" in res.stderr
    # out of the parameter table's range: an argument error before anything is sent (issue 13)
    res = gs("--speedup", "max", "params", "set", "failsafe_timeout", "5")
    assert res.returncode == 2 and "usage:" in res.stderr
    assert "failsafe_timeout" in res.stderr and "100" in res.stderr  # names the limit


@pytest.mark.slow
def test_port_that_disappears_mid_session_is_reported_and_the_recording_finished(
        tmp_path: Path) -> None:
    emu = subprocess.Popen([sys.executable, "-m", "firmware_emulator", "--quiet"],
                           stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        assert emu.stdout is not None
        port = emu.stdout.readline().strip()
        assert port.startswith("/dev/")
        out = tmp_path / "cut.mcap"
        rec = subprocess.Popen([*GS, "--port", port, "record", str(out), "--duration", "60"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and (not out.exists() or out.stat().st_size < 20_000):
            assert rec.poll() is None, rec.communicate()
            time.sleep(0.05)  # polling a file's growth: there is no event to wait on
        assert out.stat().st_size >= 20_000
    finally:
        emu.send_signal(signal.SIGKILL)  # the device vanishes: the pty's master closes
        emu.wait(10)
    _stdout, stderr = rec.communicate(timeout=30)
    assert rec.returncode == 1, stderr
    assert port in stderr and "Traceback" not in stderr
    recording = Recording(out)
    assert recording.complete  # finished, not truncated
    assert recording.info().message_count > 100
    assert os.path.getsize(out) > 20_000
