"""The C decoder fuzzed as the Python one is: protocol/fuzz.py's mutation engine (ported bit for
bit into the harness) under UBSan and ASan, and every outcome cross-checked with StreamDecoder."""

from __future__ import annotations

import os
import random
import signal
from pathlib import Path

import pytest

from protocol import cfuzz
from protocol.fuzz import mutate, seed_frames


@pytest.fixture(scope="module")
def harnesses(host_build: Path) -> dict[str, Path]:
    found = cfuzz.available()
    assert "ubsan" in found, "make host builds the UBSan harness"
    return found


def _asan(harnesses: dict[str, Path]) -> Path:
    if "asan" not in harnesses:
        pytest.skip("AddressSanitizer: no system gcc or clang (ziglang's cc does not link the "
                    "ASan run-time), so fuzz_asan was not built")
    return harnesses["asan"]


@pytest.mark.parametrize("seed", [1, 2**40 + 3])
def test_the_harness_draws_exactly_the_python_engines_inputs(harnesses: dict[str, Path],
                                                              seed: int) -> None:
    assert cfuzz.engine_matches(harnesses["ubsan"], 3000, seed) is None


@pytest.mark.slow
def test_a_million_inputs_under_ubsan(harnesses: dict[str, Path], tmp_path: Path) -> None:
    report = cfuzz.run_generated(harnesses["ubsan"], 1_000_000, 1, tmp_path)
    assert report.ok, f"{report.detail}\ninput saved to {report.crash_file}"
    assert report.inputs == 1_000_000
    # the CRC fix-up gets inputs past the CRC: every error kind and real frames are reached
    assert report.frames_decoded > 100_000
    assert all(n > 1000 for n in report.errors_by_kind.values()), report.errors_by_kind


@pytest.mark.slow
def test_inputs_under_asan(harnesses: dict[str, Path], tmp_path: Path) -> None:
    report = cfuzz.run_generated(_asan(harnesses), 250_000, 3, tmp_path)
    assert report.ok, f"{report.detail}\ninput saved to {report.crash_file}"
    assert report.inputs == 250_000


@pytest.mark.slow
def test_c_and_python_decoders_agree_on_fuzz_inputs(harnesses: dict[str, Path],
                                                     tmp_path: Path) -> None:
    rng = random.Random(2)
    corpus = seed_frames()
    inputs = [mutate(rng, corpus) for _ in range(30_000)]
    report = cfuzz.cross_check(harnesses["ubsan"], inputs, tmp_path)
    assert not report.crashed, report.detail
    assert report.mismatches == []
    assert report.cross_checked == len(inputs)


def test_kept_regression_inputs_replay_clean(harnesses: dict[str, Path], tmp_path: Path) -> None:
    kept = cfuzz.regression_inputs()
    assert len(kept) >= 8
    for path in harnesses.values():
        report = cfuzz.cross_check(path, [data for _, data in kept], tmp_path)
        assert not report.crashed, f"{path.name}: {report.detail}"
        assert report.mismatches == [], [f"{kept[int(m.split()[1])][0]}: {m}"
                                          for m in report.mismatches]


def test_a_difference_is_reported_with_what_differs() -> None:
    data = seed_frames()[2] + b"\x05\x11\x00"
    outcomes, stats, enc, dec = cfuzz.python_result(data)
    c_out = [o[:5] for o in outcomes]
    assert cfuzz._compare(data, (c_out, stats, enc, dec)) is None
    wrong = list(stats)
    wrong[2] += 1
    assert "stats" in (cfuzz._compare(data, (c_out, tuple(wrong), enc, dec)) or "")
    frame = c_out[0]
    bad = [(*frame[:4], bytes([frame[4][0] ^ 1]) + frame[4][1:]), *c_out[1:]]
    assert "payload" in (cfuzz._compare(data, (bad, stats, enc, dec)) or "")
    assert "outcome 1" in (cfuzz._compare(data, ([*c_out[:1], ("crc",)], stats, enc, dec))
                           or "")


@pytest.mark.parametrize("which", ["ubsan", "asan"])
def test_a_crashing_input_is_saved(harnesses: dict[str, Path], tmp_path: Path,
                                   monkeypatch: pytest.MonkeyPatch, which: str) -> None:
    path = harnesses["ubsan"] if which == "ubsan" else _asan(harnesses)
    monkeypatch.setitem(os.environ, "GP_FUZZ_SELFTEST_CRASH_AT", "57")
    report = cfuzz.run_generated(path, 100, 9, tmp_path)
    assert report.crashed
    assert str(-signal.SIGSEGV) in report.detail or "SEGV" in report.detail, report.detail
    rng = random.Random(9)
    corpus = seed_frames()
    inputs = [mutate(rng, corpus) for _ in range(58)]
    assert Path(report.crash_file).read_bytes() == inputs[57]


def test_cfuzz_command_line(harnesses: dict[str, Path], tmp_path: Path) -> None:
    import subprocess
    import sys

    run = [sys.executable, "-m", "protocol", "cfuzz"]
    proc = subprocess.run([*run, "--runs", "2000", "--cross-check", "200", "--seed", "4",
                           "--crash-dir", str(tmp_path)], capture_output=True, text=True,
                          check=False, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "fuzz_ubsan: 2000 inputs (seed 4)" in proc.stdout
    assert "cross-checked" in proc.stdout and proc.stdout.count(": ok") == 2 * len(harnesses)
    assert list(tmp_path.iterdir()) == []
    for bad in (["--runs", "-1"], ["--seed", "x"], ["--cross-check", "1.5"]):
        proc = subprocess.run([*run, *bad], capture_output=True, text=True, check=False)
        assert proc.returncode == 2 and "usage:" in proc.stderr, bad
