"""Issue 13, items 2, 6, 8, 9: bad arguments are refused in the operator's units and names, and
nothing the operator has is overwritten without --force."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from groundstation.cli.main import main
from protocol import PARAMS, CmdStraight, argtypes


def _usage_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: groundstation") and "Traceback" not in err
    return err.strip().splitlines()[-1]


@pytest.mark.parametrize(("argv", "words"), [
    (["params", "set", "kp", "nan"], ["kp", "from 0 to 1000 mm/s/deg", "'nan'"]),
    (["params", "set", "kp", "inf"], ["kp", "from 0 to 1000 mm/s/deg", "'inf'"]),
    (["params", "set", "kp", "-inf"], ["kp", "from 0 to 1000 mm/s/deg", "'-inf'"]),
    (["params", "set", "kp", "1e30"], ["kp", "from 0 to 1000 mm/s/deg"]),
    (["params", "set", "dead_zone", "-1e3"], ["dead_zone", "from 0 to 10000 mdeg"]),
    (["params", "set", "pid_a", "1"], ["pid_a is read-only"]),
    (["run", "straight", "--distance", "nan", "--speed", "0.3"],
     ["--distance", "from -100 to 100 m", "'nan'"]),
    (["run", "straight", "--distance", "inf", "--speed", "0.3"], ["--distance", "'inf'"]),
    (["run", "straight", "--distance", "-inf", "--speed", "0.3"], ["--distance", "'-inf'"]),
    (["run", "turn", "--angle", "nan", "--speed", "0.3"],
     ["--angle", "from -3600 to 3600 degrees"]),
    (["run", "turn", "--angle", "1e6", "--speed", "0.3"],
     ["--angle", "from -3600 to 3600 degrees", "'1e6'"]),
    (["run", "straight", "--distance", "1", "--speed", "100"],
     ["--speed", "from 0.001 to 2 m/s", "'100'"]),
    (["run", "straight", "--distance", "1", "--speed", "0.0004"], ["--speed", "m/s"]),
    (["run", "polygon", "--sides", "2", "--side", "1", "--speed", "0.3"],
     ["--sides", "from 3 to 24"]),
    (["run", "polygon", "--sides", "4", "--side", "0.01", "--speed", "0.3"],
     ["--side", "from 0.1 to 100 m"]),
    (["calibrate", "--duration", "nan"], ["--duration", "from 0.1 to 60 s"]),
    (["--speedup", "inf", "status"], ["--speedup", "'max'"]),
    (["replay", "x.mcap", "--speed", "nan"], ["--speed", "'max'"]),
    (["replay", "x.mcap", "--start", "-1"], ["--start", ">= 0 s"]),
    (["replay", "x.mcap", "--messages", "NOPE"], ["NOPE", "TELEMETRY"]),
])
def test_bad_values_are_refused_in_the_operators_units(
        argv: list[str], words: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    line = _usage_error(argv, capsys)
    for word in words:
        assert word in line, line
    for internal in ("_mm", "mdeg=", "param_id", "NaN", "Overflow"):
        assert internal not in line, line


def test_a_negative_distance_in_any_notation_is_a_value() -> None:
    parser = argtypes.ArgumentParser(prog="t")
    parser.add_argument("--distance", type=float)
    parser.add_argument("value", type=float)
    # argparse's private pattern is what makes this work: fail loudly if argparse drops it
    assert parser.parse_args(["--distance", "-1e3", "-2.5e-1"]) == argparse.Namespace(
        distance=-1000.0, value=-0.25)


def test_one_wording_for_every_cli_type() -> None:
    speed = argtypes.field_number(CmdStraight, "speed_mm_s", "m/s", 1e-3, what="a speed")
    assert speed("0.48") == 0.48
    cases = [(speed, "9", "expected a speed from 0.001 to 2 m/s, got '9'"),
             (argtypes.probability(), "nan", "expected a probability from 0 to 1, got 'nan'"),
             (argtypes.integer(1, None, what="a count"), "x", "expected a count >= 1, got 'x'"),
             (argtypes.number(0.0, None, "s", lo_open=True), "0",
              "expected a number > 0 s, got '0'"),
             (argtypes.speedup(), "-1", "expected a speed-up factor > 0 or 'max', got '-1'")]
    for parse, text, message in cases:
        with pytest.raises(argparse.ArgumentTypeError) as exc:
            parse(text)
        assert str(exc.value) == message


@pytest.mark.parametrize("argv", [
    ["firmware-emulator", "--fault-drop", "nan"],
    ["firmware-emulator", "--fault-cut-for", "inf"],
    ["firmware-emulator", "--fault-delay-ms", "-1"],
])
def test_the_emulator_cli_uses_the_same_wording(argv: list[str],
                                                capsys: pytest.CaptureFixture[str]) -> None:
    from firmware_emulator.cli import main as emulator_main

    with pytest.raises(SystemExit) as exc:
        emulator_main(argv[1:])
    assert exc.value.code == 2
    assert "expected a " in capsys.readouterr().err


@pytest.mark.parametrize(("argv", "words"), [
    (["params", "set", "0", "1"], ["no parameter has id 0", f"1 to {len(PARAMS)}"]),
    (["params", "get", "nope"], ["unknown parameter 'nope'", "dead_zone"]),
])
def test_unknown_parameters_are_named_before_connecting(
        argv: list[str], words: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "PARAM_GET" not in err
    for word in words:
        assert word in err


def test_an_empty_time_range_names_the_recordings_span(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], short_recording: Path) -> None:
    assert main(["replay", str(short_recording), "--start", "100", "--speed", "max"]) == 1
    err = capsys.readouterr().err
    assert "nothing from 100 s to the end" in err and "None" not in err
    assert "the recording holds 0 to" in err


# --- item 2: existing files -----------------------------------------------------------------------


def _refused(argv: list[str], victim: Path, capsys: pytest.CaptureFixture[str]) -> str:
    before = victim.read_bytes()
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--force" in err
    assert victim.read_bytes() == before  # untouched
    return err


def test_record_recover_and_export_refuse_to_overwrite(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], short_recording: Path) -> None:
    old = tmp_path / "s.mcap"
    old.write_bytes(b"the previous run" * 1000)
    err = _refused(["run", "straight", "--distance", "1", "--speed", "0.3", "--speedup", "max",
                    "--record", str(old)], old, capsys)
    assert "16 kB" in err
    _refused(["record", str(old), "--duration", "1"], old, capsys)
    _refused(["recover", str(short_recording), str(old)], old, capsys)

    out = tmp_path / "csv"
    assert main(["export", str(short_recording), "--csv", str(out)]) == 0
    telemetry = out / "device_telemetry.csv"
    telemetry.write_text("mine\n")
    _refused(["export", str(short_recording), "--csv", str(out)], telemetry, capsys)
    assert main(["export", str(short_recording), "--csv", str(out), "--force"]) == 0
    assert telemetry.read_text().startswith("log_time_ns")
    assert main(["recover", str(short_recording), str(old), "--force"]) == 0
    assert old.read_bytes().startswith(b"\x89MCAP")


# --- items 9, 10: partly and wholly unreadable recordings -----------------------------------------


def test_info_on_a_truncated_file_says_where_and_what_recover_salvages(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], short_recording: Path) -> None:
    data = short_recording.read_bytes()
    for cut, salvage in ((len(data) // 2, True), (100, False), (30, False)):
        cut_file = tmp_path / f"cut{cut}.mcap"
        cut_file.write_bytes(data[:cut])
        assert main(["info", str(cut_file)]) == 0
        out = capsys.readouterr().out
        assert "NOT finished (truncated at byte " in out and f" of {cut})" in out
        for internal in ("Errno", "exceeds limit", "opcode", "unpack"):
            assert internal not in out, out
        if salvage:
            assert f"`groundstation recover {cut_file} FIXED.mcap` can salvage " in out
        else:
            assert "nothing in it can be salvaged" in out


def test_export_and_recover_of_nothing_readable_fail_and_of_a_part_warn(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], short_recording: Path) -> None:
    data = short_recording.read_bytes()
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(data[:100])
    assert main(["export", str(empty), "--csv", str(tmp_path / "e")]) == 1
    assert "nothing readable to export" in capsys.readouterr().err
    assert main(["recover", str(empty), str(tmp_path / "r.mcap")]) == 1
    assert "nothing readable to recover" in capsys.readouterr().err
    assert not (tmp_path / "r.mcap").exists()

    half = tmp_path / "half.mcap"
    half.write_bytes(data[:len(data) // 2])
    assert main(["export", str(half), "--csv", str(tmp_path / "h")]) == 0
    err = capsys.readouterr().err
    assert err.startswith(f"groundstation: warning: {half}: truncated at byte ")
    assert "the CSVs hold only the readable part, 0.00 s to " in err


def test_params_set_on_the_embedded_emulator_says_the_value_ends_with_it(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--speedup", "max", "params", "set", "dead_zone", "30"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("dead_zone") and "\nnote: set on the embedded emulator" in out
    assert "--port" in out
