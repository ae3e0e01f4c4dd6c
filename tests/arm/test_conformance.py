"""The conformance suite against the ARM image on the emulated chip: the checks of what only
the served chip does (the whole suite passes too, see firmware/README.md: about 15 minutes of
wall time on this shared machine, the chip running below real time).

The protocol logic on the chip is the C core of the native build, which tests/conformance
judges on every check, and tests/arm/test_differential.py shows that the chip answers the same
input with the same bytes as native (bad frames, unknown ids, parameters, calibration, estop
and moves included). What neither shows is the chip served on a pty to a real host: held at
t = 0, its UART's handshake, its heartbeat against our clock, its lockstep, and a command's
round trip over the line. Those are checked here; duplicates, unknown-ids, corruption,
version-mismatch, invalid-arguments, not-calibrated, derived-params and estop were dropped from
this list (45 of its 59 s on a loaded machine, estop's calibration included).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from firmware_emulator.arm import DEFAULT_ELF

CHECKS = ("hold-at-start", "handshake", "heartbeat", "param-get-set", "short-commands",
          "lockstep-advertised")

pytestmark = pytest.mark.skipif(not DEFAULT_ELF.exists(),
                                reason="no ARM image: `make firmware` builds it")


@pytest.mark.slow
def test_conformance_against_the_emulated_chip() -> None:
    argv = [sys.executable, "-m", "groundstation.cli.main", "conformance", "--speedup", "max",
            "--emulator-args", "--firmware arm", "--timeout", "10", "--move-timeout", "400",
            "--json"]
    for name in CHECKS:
        argv += ["--check", name]
    res = subprocess.run(argv, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout + res.stderr[-3000:]
    doc = json.loads(res.stdout)
    assert doc["passed"] is True
    statuses = {r["name"]: r["status"] for r in doc["results"]}
    assert all(statuses[name] == "pass" for name in CHECKS), statuses
