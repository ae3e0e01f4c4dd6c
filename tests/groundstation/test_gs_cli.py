"""The ``groundstation`` CLI: usage errors, one-line errors, end to end against the emulator."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from gs_helpers import GS, subprocess_env

from groundstation.cli.main import build_parser, main


@pytest.mark.parametrize("argv", [
    ["run"],
    ["run", "straight", "--speed", "0.3"],
    ["run", "straight", "--distance", "1", "--speed", "fast"],
    ["run", "straight", "--distance", "1", "--speed", "0.3", "--speedup", "-2"],
    ["run", "polygon", "--sides", "4", "--speed", "0.3"],
    ["params"],
    ["params", "set", "kp"],
    ["replay"],
    ["replay", "x.mcap", "--speed", "slow"],
    ["export", "x.mcap"],
    ["record", "x.mcap"],
    ["frobnicate"],
    ["calibrate", "scale", "--turns", "9", "--truth"],
    ["calibrate", "scale", "--turns", "0", "--truth"],
    ["calibrate", "scale", "--error", "200"],
    ["calibrate", "scale", "--error", "3", "--truth"],
    ["calibrate", "sideways"],
])
def test_wrong_arguments_print_usage_and_exit_2(argv: list[str],
                                                capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: groundstation")


def _all_commands(parser=None, prefix=()):
    parser = parser or build_parser()
    for action in parser._actions:
        if action.__class__.__name__ == "_SubParsersAction":
            for name, sub in action.choices.items():
                yield (*prefix, name)
                yield from _all_commands(sub, (*prefix, name))


def test_every_subcommand_has_help(capsys: pytest.CaptureFixture[str]) -> None:
    commands = list(_all_commands())
    assert ("run", "straight") in commands and ("params", "set") in commands
    for cmd in commands:
        with pytest.raises(SystemExit) as exc:
            main([*cmd, "--help"])
        assert exc.value.code == 0
        assert capsys.readouterr().out.startswith("usage: groundstation " + " ".join(cmd))


def test_errors_are_one_line_on_stderr_with_status_1(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(tmp_path / "missing.mcap")]) == 1
    err = capsys.readouterr().err
    assert err == f"groundstation: error: {tmp_path / 'missing.mcap'}: No such file or directory\n"
    assert main(["status", "--port", "/dev/ttyUSB_gone7"]) == 1
    assert capsys.readouterr().err == ("groundstation: error: /dev/ttyUSB_gone7: No such file "
                                       "or directory\n")


def test_no_subcommand_without_ui_says_so(monkeypatch: pytest.MonkeyPatch,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(sys.modules, "groundstation.ui.app", None)  # import fails
    assert main([]) == 1
    assert "terminal UI is not available" in capsys.readouterr().err


def test_params_on_a_port(emulator: object, capsys: pytest.CaptureFixture[str]) -> None:
    port = ["--port", emulator.address]
    assert main(["params", "list", *port, "--json"]) == 0
    values = {p["name"]: p for p in json.loads(capsys.readouterr().out)}
    assert values["kp"]["unit"] == "mm/s/deg" and values["kp"]["value"] == 18.0
    assert main(["params", "set", "kp", "6.25", *port]) == 0
    assert capsys.readouterr().out.split()[:2] == ["kp", "6.25"]
    assert main(["params", "get", "kp", "--json", *port]) == 0
    assert json.loads(capsys.readouterr().out)["raw"] == 6250
    # outside the parameter table's range: refused as an argument, nothing sent (issue 13)
    with pytest.raises(SystemExit) as exc:
        main(["params", "set", "kp", "5000", *port])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "expected kp from 0 to 1000 mm/s/deg, got '5000'" in err
    assert main(["params", "get", "no_such_param", *port]) == 1
    assert "unknown parameter" in capsys.readouterr().err
    assert main(["stop", *port]) == 0
    assert capsys.readouterr().out == "CMD_STOP: COMPLETED\n"


def _gs(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([GS, *args], cwd=cwd, env=subprocess_env(), capture_output=True,
                          text=True, timeout=120)


@pytest.mark.slow
def test_run_record_info_replay_export_against_the_embedded_emulator(tmp_path: Path) -> None:
    run = _gs("run", "straight", "--distance", "2", "--speed", "0.48", "--speedup", "max",
              "--record", "logs/s.mcap", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    # the calibration decides the run, so the output says which one it had (issue 15 item 9)
    assert ("straight (distance_m=2.0, speed_m_s=0.48), gyro on (calibrated 10 s first): "
            "COMPLETED") in run.stdout
    assert "true lateral deviation" in run.stdout and "  2.0 m:" in run.stdout
    assert "calibrating" in run.stderr  # progress lines go to stderr
    assert (tmp_path / "logs" / "s.mcap").exists()

    info = _gs("info", "logs/s.mcap", "--json", cwd=tmp_path)
    assert info.returncode == 0, info.stderr
    data = json.loads(info.stdout)
    assert data["complete"] and data["counts"]["/device/move_result"] == 1
    assert data["metadata"]["emulator"]["speedup"] == "max"
    assert data["metadata"]["device_info"]["board"]

    replay = _gs("replay", "logs/s.mcap", "--speed", "10", "--json", cwd=tmp_path)
    assert replay.returncode == 0, replay.stderr
    lines = [json.loads(line) for line in replay.stdout.splitlines()]
    assert lines[-1]["summary"]["counts"]["rx MOVE_RESULT"] == 1
    assert any(rec.get("msg") == "MOVE_RESULT" for rec in lines[:-1])
    times = [rec["t"] for rec in lines[:-1]]
    assert times == sorted(times)

    export = _gs("export", "logs/s.mcap", "--csv", "out", "--topics", "telemetry", "move_result",
                 cwd=tmp_path)
    assert export.returncode == 0, export.stderr
    assert (tmp_path / "out" / "device_telemetry.csv").exists()
    assert (tmp_path / "out" / "device_move_result.csv").read_text().count("\n") == 2


@pytest.mark.slow
def test_run_json_polygon_reports_closure(tmp_path: Path) -> None:
    run = _gs("run", "polygon", "--sides", "3", "--side", "0.5", "--speed", "0.32",
              "--speedup", "max", "--json", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout)
    assert report["result"] == "COMPLETED" and report["move"]["closure"] is True
    assert report["truth"]["closure_gap_m"] < 0.2
    assert "odometry_closure_gap_m" in report
    assert run.stderr == ""  # no progress lines with --json


@pytest.mark.slow
def test_calibrate_scale_with_the_emulators_truth_writes_the_units_scale(tmp_path: Path) -> None:
    """One full turn, the end heading error from SIM_TRUTH: gyro_scale becomes 1 / the seeded
    unit's sensitivity ratio (drawn within the datasheet's +-10 %), to the turn tolerance."""
    from firmware_emulator.hardware import Plant, PlantParams

    cal = _gs("calibrate", "scale", "--turns", "1", "--truth", "--duration", "1",
              "--speedup", "max", "--seed", "4", "--json", cwd=tmp_path)
    assert cal.returncode == 0, cal.stderr
    data = json.loads(cal.stdout)
    unit = Plant(PlantParams(seed=4)).gyro.true_scale_factor
    # 0.25 deg tolerance plus the floor's scrub over 360 deg: well under 0.5 %
    assert data["gyro_scale_ppm"] == pytest.approx(1e6 / unit, rel=0.005)
    assert data["written"] is True and data["old_gyro_scale_ppm"] == 1_000_000
