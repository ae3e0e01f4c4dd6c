"""`python -m benchmarks --quick` runs each area end to end and writes every required figure.

Timing targets are never asserted here: on a shared machine they are the benchmarks' business
(benchmarks/RESULTS.md reports met or missed), not a test's.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: area -> keys its section must hold as numbers (what the README and the lead read)
REQUIRED = {
    "codec": ("encode_ratio_vs_pymavlink", "decode_ratio_vs_pymavlink", "decode_1byte_rate",
              "mixed_stream_rate", "encode_pure_ratio_vs_pymavlink",
              "decode_pure_ratio_vs_pymavlink"),
    "link": ("saturated_fraction_115k2", "saturated_fraction_921k", "rtt_p50_ms_115k2",
             "rtt_p99_ms_115k2", "rtt_p99_vs_wire_921k"),
    "emulator": ("realtime_factor", "realtime_factor_native", "realtime_factor_pty_max",
                 "pty_vs_inprocess_ratio",
                 "batch8_robot_seconds_per_s"),
    "recording": ("write_messages_per_s", "write_ratio_vs_plain_writer",
                  "seek_first_message_ms", "replay_messages_per_s", "ui_open_s_1min"),
    "ui": ("cpu_s_per_s", "key_switch_p50_ms", "key_typing_p50_ms", "key_switch_samples"),
    "soak": ("completion_rate", "run_wall_p50_s"),
}


def _bench(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "benchmarks", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=230, check=False)


# One area per test (`--only AREA`, each in a directory of its own): the areas are independent
# child processes, so the xdist workers run them side by side, where one whole quick run was
# the suite's longest test (70 s alone, mostly measurement windows).
@pytest.mark.slow
@pytest.mark.timeout(240)
@pytest.mark.parametrize("area", list(REQUIRED))
def test_quick_run_of_each_area_writes_every_required_key(area: str, tmp_path: Path) -> None:
    pytest.importorskip("pymavlink")  # the bench extra: `make bench` installs it
    proc = _bench("--only", area, "--quick", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = json.loads((tmp_path / "results.json").read_text(encoding="utf-8"))
    assert results["quick"] is True
    machine = results["machine"]
    assert machine["nproc"] and machine["cpu_model"] and machine["python"] and machine["date"]
    assert list(results["sections"]) == [area]
    section = results["sections"][area]
    assert section["error"] is None, f"{area}: {section['error']}"
    assert section["command"].endswith(f"-m benchmarks --only {area} --quick")
    for key in REQUIRED[area]:
        value = results[area].get(key)
        assert isinstance(value, int | float), f"{area}.{key} = {value!r}"
    for fig in section["figures"]:
        assert fig["status"] in ("met", "missed", "reported", "error")
    table = (tmp_path / "RESULTS.md").read_text(encoding="utf-8")
    assert "Quick mode" in table
    if area == "codec":
        assert "| codec | encode rate, ours / pymavlink |" in table
    if area == "soak":  # the lossy soak's seeds 1-2 (tests/robustness runs the others)
        assert results["soak"]["completion_rate"] == 1.0, section["details"]


def test_a_whole_run_writes_every_area_in_order(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """Without --only every area runs, in AREAS' order, into one results.json and RESULTS.md
    (each area's child stubbed here: the tests above run each for real)."""
    sys.path.insert(0, str(ROOT))
    try:
        from benchmarks import AREAS
        from benchmarks import __main__ as bench
        from benchmarks.report import Section
    finally:
        sys.path.remove(str(ROOT))
    ran: list[str] = []

    def fake_area(area: str, quick: bool) -> Section:
        ran.append(area)
        sec = Section(area, area.title(), quick=quick, command=f"x --only {area} --quick")
        sec.add("k", f"{area} figure", 1.0, "x")
        return sec

    monkeypatch.setattr(bench, "run_area", fake_area)
    assert bench.main(["--quick", "--out", str(tmp_path)]) == 0
    assert ran == list(AREAS) == list(REQUIRED)
    results = json.loads((tmp_path / "results.json").read_text(encoding="utf-8"))
    assert results["quick"] is True and results["command"].endswith("-m benchmarks --quick")
    assert list(results["sections"]) == list(AREAS)
    assert all(results[a] == {"k": 1.0} for a in AREAS)
    table = (tmp_path / "RESULTS.md").read_text(encoding="utf-8")
    assert "Quick mode" in table and all(f"| {a} | {a} figure |" in table for a in AREAS)


def test_a_missed_target_says_by_how_much() -> None:
    sys.path.insert(0, str(ROOT))
    try:
        from benchmarks.report import Figure
    finally:
        sys.path.remove(str(ROOT))
    missed = Figure("r", "ratio", 4.0, "x", target=(">=", 5.0))
    assert missed.status == "missed" and "20 % short" in missed.shortfall
    assert Figure("r", "ratio", 6.0, "x", target=(">=", 5.0)).status == "met"
    slow = Figure("l", "latency", 150.0, "ms", target=("<", 100.0))
    assert slow.status == "missed" and "50 % over" in slow.shortfall
    lossy = Figure("f", "utilisation", 0.99, "fraction", target=(">=", 0.9),
                   failed_condition="not lossless: 3 frames lost")
    assert lossy.status == "missed" and lossy.value == 0.99  # the measurement is kept as is
    assert Figure("x", "no target", 1.0, "x").status == "reported"
