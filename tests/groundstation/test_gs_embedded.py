"""The embedded emulator: a child process on a pty, started, connected and stopped."""

from __future__ import annotations

import threading

import pytest

from groundstation.errors import EmbeddedEmulatorError
from groundstation.link import EmbeddedEmulator, EmbeddedTransport, Link, open_link


def test_open_link_starts_and_stops_the_emulator() -> None:
    link = open_link(None, speedup="max", seed=4)
    emulator = link.transport.emulator
    try:
        assert emulator.running and link.port.startswith("/dev/")
        assert link.device_info is not None
        assert link.stop().wait(10).ok
    finally:
        link.close()
    assert not emulator.running and emulator.proc.returncode == 0  # clean SIGTERM exit


def test_emulator_opened_from_a_worker_thread_outlives_the_thread() -> None:
    links: list[Link] = []
    worker = threading.Thread(target=lambda: links.append(open_link(None, speedup="max")))
    worker.start()
    worker.join(30)
    link = links[0]
    try:
        assert link.transport.emulator.running
        assert link.param_get("kp").wait(10).ok
    finally:
        link.close()


def test_bad_emulator_options_report_the_emulators_own_message() -> None:
    link = Link(EmbeddedTransport(EmbeddedEmulator(extra_args=["--no-such-option"])))
    with pytest.raises(EmbeddedEmulatorError) as exc:
        link.open()
    text = str(exc.value)
    assert "exited with status 2 before printing its port" in text
    assert "--no-such-option" in text  # argparse's line from the child's stderr
