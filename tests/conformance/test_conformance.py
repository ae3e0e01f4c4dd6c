"""The conformance suite passes against the emulator over a real pty and fails broken devices."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from broken_devices import BROKEN, SERVER_OPTIONS

from firmware_emulator.server import EmulatorServer
from groundstation.conformance.checks import CHECKS
from groundstation.conformance.runner import render_table, run_suite
from groundstation.link.transport import SerialTransport


@pytest.mark.slow
def test_cli_passes_against_the_embedded_emulator() -> None:
    res = subprocess.run([sys.executable, "-m", "groundstation.cli.main", "conformance",
                          "--speedup", "max", "--timeout", "5", "--json"], capture_output=True,
                         text=True, timeout=240)
    assert res.returncode == 0, res.stdout + res.stderr[-3000:]
    doc = json.loads(res.stdout)
    assert doc["passed"] is True
    statuses = {r["name"]: r["status"] for r in doc["results"]}
    # the emulator has every capability, so there is nothing for it to refuse as UNSUPPORTED
    assert statuses == {c.name: "skip" if c.name == "unsupported" else "pass" for c in CHECKS}


@pytest.mark.slow
def test_cli_table_and_usage_errors() -> None:
    res = subprocess.run([sys.executable, "-m", "groundstation.cli.main", "conformance",
                          "--speedup", "max", "--timeout", "5", "--check", "heartbeat"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "heartbeat" in res.stdout and "PASS" in res.stdout and "passed, 0 failed" in res.stdout
    bad = subprocess.run([sys.executable, "-m", "groundstation.cli.main", "conformance",
                          "--check", "no-such-check"], capture_output=True, text=True)
    assert bad.returncode == 2 and "usage:" in bad.stderr


def test_missing_port_fails_cleanly() -> None:
    res = subprocess.run([sys.executable, "-m", "groundstation.cli.main", "--port",
                          "/dev/ttyNOPE9", "conformance"], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 1
    assert "/dev/ttyNOPE9" in res.stderr


def _subset(factory: object, checks: set[str], **options: object) -> list:
    options.setdefault("speedup", "max")
    server = EmulatorServer(device_factory=factory, **options)
    path = server.start()
    try:
        # a reply normally takes milliseconds: 5 s is for a machine loaded by xdist workers
        # (the late-acks device waits it out at each of its 7 commands)
        return run_suite(SerialTransport(path), only=checks, timeout=5.0, move_timeout=30)
    finally:
        server.stop()


@pytest.mark.parametrize(("speedup", "detail"), [
    ("max", "held: nothing sent"),  # accelerated: held at t = 0, the check judges it
    (1.0, "no LOCKSTEP"),  # real time, like a board: not held, and passes trivially
])
def test_hold_at_start_passes_on_the_emulator(speedup: object, detail: str) -> None:
    results = _subset(None, {"hold-at-start"}, speedup=speedup)
    hold = next(r for r in results if r.name == "hold-at-start")
    assert results[0] is hold  # first: nothing was sent to the device before it
    assert hold.status == "pass" and hold.detail.startswith(detail), render_table(results)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(BROKEN))
def test_broken_device_fails_its_check(name: str) -> None:
    factory, must_fail = BROKEN[name]
    options = SERVER_OPTIONS.get(name, {})
    results = _subset(factory, must_fail, **options)
    failed = {r.name for r in results if r.status == "fail"}
    assert must_fail <= failed, render_table(results)
    # the same checks pass on the conformant emulator: the failure is the fault's, not the
    # subset's (a check that moves the robot gets its calibration first)
    control = _subset(None, must_fail, **options)
    assert all(r.status == "pass" for r in control), render_table(control)
