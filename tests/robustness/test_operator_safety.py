"""Issue 13, items 1, 3, 7: a second station cannot take a port over; a full disk stops the
recording, not the move."""

from __future__ import annotations

import errno
import io
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from groundstation.cli.main import main
from groundstation.errors import PortInUse, RecordingError
from groundstation.link import Link, SerialTransport
from groundstation.recording import Recorder, Recording, recover
from groundstation.recording import writer as writer_mod
from protocol import FrameEncoder, StreamDecoder, Telemetry

# --- item 1: exclusive ports ----------------------------------------------------------------------


def test_a_second_opener_is_refused_and_told_who_holds_the_port() -> None:
    master, slave = os.openpty()  # a real pty, opened with real pyserial
    try:
        path = os.ttyname(slave)
        first = SerialTransport(path)
        first.open()
        try:
            second = SerialTransport(path)
            with pytest.raises(PortInUse) as exc:
                second.open()
            assert str(exc.value).startswith(f"{path}: in use by pid {os.getpid()} (")
            assert not second.is_open
            first.write(b"still mine")  # the first opener is untouched
            assert os.read(master, 100) == b"still mine"
        finally:
            first.close()
        second.open()  # free again once the first closed it
        second.close()
    finally:
        os.close(master)
        os.close(slave)


@pytest.mark.slow
def test_a_second_ground_station_leaves_the_running_one_alone(emulator: Any) -> None:
    holder = Link(SerialTransport(emulator.address))
    holder.open()
    try:
        res = subprocess.run([sys.executable, "-m", "groundstation.cli.main", "--port",
                              emulator.address, "status"], capture_output=True, text=True,
                             timeout=60)
        assert res.returncode == 1
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in res.stderr
        assert f"{emulator.address}: in use by pid {os.getpid()}" in lines[0]
        # the first station still commands the robot
        assert holder.param_get("kp").wait(10).param_values
    finally:
        holder.close()


# --- item 3: a full disk --------------------------------------------------------------------------


class _SmallDisk(io.FileIO):
    """A file on a disk with ``room`` bytes left: then ENOSPC, as the OS says it."""

    room = 0

    def write(self, data: Any) -> int:
        if self.tell() + len(data) > self.room:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return super().write(data)


@pytest.fixture
def small_disk(monkeypatch: pytest.MonkeyPatch) -> type[_SmallDisk]:
    def fake_open(path: Any, mode: str = "r", *args: Any, **kwargs: Any) -> Any:
        assert mode == "wb"
        return io.BufferedWriter(_SmallDisk(path, "wb"))

    monkeypatch.setattr(writer_mod, "open", fake_open, raising=False)
    _SmallDisk.room = 120_000
    return _SmallDisk


def _telemetry_frames(n: int) -> list[Any]:
    enc, dec = FrameEncoder(), StreamDecoder()
    wire = b"".join(enc.encode(Telemetry(time_ms=10 * k, x_mm=k)) for k in range(n))
    return list(dec.feed(wire))


def test_disk_full_stops_the_recording_once_and_keeps_it_recoverable(
        small_disk: type[_SmallDisk], tmp_path: Path) -> None:
    path = tmp_path / "full.mcap"
    warnings: list[str] = []
    rec = Recorder(path, on_write_error=warnings.append)
    for k, frame in enumerate(_telemetry_frames(20_000)):
        rec.on_frame(frame, 1_000_000_000 + k * 10_000_000)  # never raises into the link
        if k % 500 == 0:
            rec.flush()
    rec.close()
    rec.close()
    assert len(warnings) == 1 and "No space left on device" in warnings[0]
    assert rec.write_error is not None and str(path) in warnings[0]
    assert path.stat().st_size <= small_disk.room
    salvaged = recover(path, tmp_path / "fixed.mcap")
    assert salvaged.messages > 1000 and Recording(tmp_path / "fixed.mcap").complete


@pytest.mark.slow
def test_a_run_onto_a_full_disk_still_reports_the_move(
        small_disk: type[_SmallDisk], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "run.mcap"
    status = main(["run", "straight", "--distance", "2", "--speed", "0.48", "--speedup", "max",
                   "--record", str(path)])
    out, err = capsys.readouterr()
    assert status == 3  # the move done, its recording incomplete
    assert "COMPLETED" in out and "odometry:" in out and "truth:" in out
    assert "recording INCOMPLETE" in out and "No space left on device" in out
    assert err.count("warning") == 1 and "Traceback" not in err
    assert recover(path, tmp_path / "fixed.mcap").messages > 100


def test_a_recording_that_cannot_start_is_one_line(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    with pytest.raises(RecordingError, match="/dev/full: cannot record: No space left"):
        Recorder("/dev/full")
    assert main(["run", "straight", "--distance", "1", "--speed", "0.3", "--speedup", "max",
                 "--record", "/dev/full"]) == 1
    err = capsys.readouterr().err
    assert err == "groundstation: error: /dev/full: cannot record: No space left on device\n"


def test_export_into_an_unwritable_place_is_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], short_recording: Path) -> None:
    out = tmp_path / "csv"
    (out / "device_telemetry.csv").mkdir(parents=True)  # refused even to root: a directory
    assert main(["export", str(short_recording), "--csv", str(out), "--force"]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "device_telemetry.csv" in err and "Is a directory" in err


# --- item 12: what the link went through is part of the result ------------------------------------


@pytest.mark.slow
def test_a_run_through_a_cut_and_noisy_link_reports_it(
        capsys: pytest.CaptureFixture[str]) -> None:
    # 1 s calibration: the cut (3 s in) must fall in the move, as before the 10 s default
    args = ["run", "straight", "--distance", "2", "--speed", "0.32", "--speedup", "2",
            "--seed", "2", "--calibrate-duration", "1", "--emulator-args",
            "--fault-cut-at 3 --fault-cut-for 3 --fault-flip 0.0005 --fault-seed 5"]
    main([*args, "--json"])
    report = json.loads(capsys.readouterr().out)
    link = report["link"]
    assert link["outages"] >= 1 and link["outage_s"] > 0.5
    assert link["lost_frames"] > 0 and link["bad_frames"] > 0
    assert link["failsafes"] >= 1  # 3 s without host frames: the device's failsafe tripped
    assert {"reboots", "retransmits", "command_timeouts", "loss_percent"} <= set(link)
    main(args)
    text = capsys.readouterr().out
    (line,) = [t for t in text.splitlines() if t.startswith("  link: ")]
    assert "outage" in line and "frames lost" in line and "bad frame" in line
    assert "  odometry: " in text  # the result or why there is none, never nothing


@pytest.mark.slow
def test_a_clean_run_says_its_link_was_clean(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "turn", "--angle", "30", "--speed", "0.3", "--speedup", "max"]) == 0
    out = capsys.readouterr().out
    assert "  link: clean (nothing lost, nothing bad)" in out and "  odometry: " in out


# --- item 11 --------------------------------------------------------------------------------------


def test_status_shows_the_current_state_and_counters_that_agree(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["status", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["state"] == "IDLE"  # not the FAILSAFE of the boot-time DEVICE_STATUS
    assert data["device_status"]["frames_rx"] > 0
    rx = data["link"]["rx"]
    assert rx["frames"] == sum(rx["by_type"].values()) > 0
