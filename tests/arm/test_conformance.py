"""The conformance suite against the ARM image on the emulated chip: the checks that do not
drive long moves, in the suite's time (the whole suite passes too, see firmware/README.md:
about 15 minutes of wall time on this shared machine, the chip running below real time)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from firmware_emulator.arm import DEFAULT_ELF

CHECKS = ("hold-at-start", "handshake", "heartbeat", "param-get-set", "derived-params",
          "short-commands", "not-calibrated", "estop", "invalid-arguments", "duplicates",
          "unknown-ids", "corruption", "version-mismatch", "lockstep-advertised")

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
