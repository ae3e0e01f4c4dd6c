"""Fixtures of the UI tests: apps over the fixed-data fake backend, and over the real link
layer with the embedded emulator."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator

import pytest
from ui_support import FakeClock

from groundstation.ui.app import GroundStationApp
from groundstation.ui.fake import FIXED_EPOCH, FakeBackend
from groundstation.ui.link_backend import LinkBackend


@pytest.fixture(autouse=True)
def utc() -> Iterator[None]:
    """Log lines show local clock times: pin the zone so snapshots match everywhere."""
    old = os.environ.get("TZ")
    os.environ["TZ"] = "UTC"
    time.tzset()
    yield
    if old is None:
        os.environ.pop("TZ", None)
    else:
        os.environ["TZ"] = old
    time.tzset()


@pytest.fixture
def replay_clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def make_fake_app(tmp_path, replay_clock: FakeClock) -> Callable[..., GroundStationApp]:
    """``make_fake_app(**backend_options)`` -> an app over a FakeBackend, fixed clocks."""

    def make(backend: FakeBackend | None = None, **options: object) -> GroundStationApp:
        backend = backend if backend is not None else FakeBackend(**options)
        return GroundStationApp(backend, log_dir=tmp_path / "logs", replay_clock=replay_clock,
                                wall_clock=lambda: FIXED_EPOCH + 30.0)

    return make


@pytest.fixture
def emulator_backend() -> Iterator[LinkBackend]:
    """The real link layer with the embedded emulator (a child process on a pty), 10x speed.

    Its failsafe is the longest the firmware allows (10 s of device time, 1 s of wall time at
    10x): the default 500 ms is 50 ms of wall time here, which any stall of this loaded test
    process outlasts (a scale calibration was aborted ABORTED_FAILSAFE in a CI run). No test
    on this fixture is about the failsafe; tests/robustness and the conformance suite are."""
    backend = LinkBackend(None, speedup=10, seed=3,
                          emulator_args=("--param", "failsafe_timeout=10000"))
    yield backend
    backend.close()
