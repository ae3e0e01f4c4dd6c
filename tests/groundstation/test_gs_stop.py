"""Issue 13 item 4: an interrupted run keeps sending CMD_STOP until the device acknowledges it
or a short deadline passes, and says which."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest
from gs_fakedevice import linked
from gs_helpers import ctrl_c_reaches_the_child

from groundstation.link import Link, MemoryTransport
from groundstation.moves import stop_robot
from protocol import CmdStop, decode_frame


class _LosesStops(MemoryTransport):
    """The host's end of a link on which the first ``lose`` CMD_STOP frames never arrive."""

    lose = 0
    lost = 0

    def write(self, data: bytes) -> None:
        frames = [f for f in data.split(b"\x00") if f]
        kept = []
        for f in frames:
            if isinstance(decode_frame(f).msg, CmdStop) and self.lost < self.lose:
                self.lost += 1
                continue
            kept.append(f + b"\x00")
        if kept or not frames:
            super().write(b"".join(kept) if frames else data)


@pytest.fixture
def lossy_stop_link() -> Iterator[tuple[Link, _LosesStops]]:
    host, device = MemoryTransport.pair()
    host.__class__ = _LosesStops
    with linked(host, device) as (link, _dev):
        yield link, host


def test_a_stop_lost_with_all_its_retries_is_sent_again(
        lossy_stop_link: tuple[Link, _LosesStops]) -> None:
    link, transport = lossy_stop_link
    transport.lose = 5  # the first request and all three SPEC §8 retries, and one more
    outcome = stop_robot(link, deadline_s=5.0)
    assert outcome.acknowledged and outcome.sends >= 6
    assert "robot stopped: CMD_STOP acknowledged after" in str(outcome)


def test_a_stop_never_acknowledged_says_so(
        lossy_stop_link: tuple[Link, _LosesStops]) -> None:
    link, transport = lossy_stop_link
    transport.lose = 10_000
    outcome = stop_robot(link, deadline_s=1.5)
    assert not outcome.acknowledged and outcome.sends >= 4
    assert "NOT acknowledged" in str(outcome) and "failsafe" in str(outcome)


@pytest.mark.slow
def test_ctrl_c_during_a_run_waits_for_the_stops_ack_and_says_so() -> None:
    # a short calibration: the test is about Ctrl-C during the move, not the 10 s default
    proc = subprocess.Popen([sys.executable, "-m", "groundstation.cli.main", "run", "straight",
                             "--distance", "10", "--speed", "0.4", "--calibrate-duration", "1",
                             "--speedup", "1"],  # at max the move could end before the signal
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=ctrl_c_reaches_the_child)
    assert proc.stderr is not None
    deadline = time.monotonic() + 60
    for line in proc.stderr:  # wait for the move to start: its first progress line
        if line.startswith("straight") or time.monotonic() > deadline:
            break
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130
    assert err.strip().splitlines()[-1].startswith(
        "groundstation: interrupted; robot stopped: CMD_STOP acknowledged after 1 send")
