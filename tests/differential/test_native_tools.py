"""The tools run the model as they run the C firmware (the default): simulate, conformance."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from groundstation.conformance.checks import CHECKS


def _simulate(firmware: str) -> str:
    res = subprocess.run([sys.executable, "-m", "firmware_emulator", "simulate", "turn",
                          "--angle", "90", "--speed", "0.3", "--seed", "4", "--json",
                          "--firmware", firmware], capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout


@pytest.mark.slow
def test_simulate_gives_the_same_result_with_either_firmware() -> None:
    model, native = _simulate("model"), _simulate("native")
    assert json.loads(model)["move_result"]["result_name"] == "COMPLETED"
    assert native == model


@pytest.mark.slow
def test_conformance_passes_against_the_model_too() -> None:
    # (tests/conformance runs it against the default, the native firmware)
    res = subprocess.run([sys.executable, "-m", "groundstation.cli.main", "conformance",
                          "--speedup", "max", "--timeout", "5", "--emulator-args",
                          "--firmware model", "--json"], capture_output=True, text=True,
                         timeout=240)
    assert res.returncode == 0, res.stdout + res.stderr[-3000:]
    doc = json.loads(res.stdout)
    assert doc["passed"] is True
    statuses = {r["name"]: r["status"] for r in doc["results"]}
    assert statuses == {c.name: "skip" if c.name == "unsupported" else "pass" for c in CHECKS}
