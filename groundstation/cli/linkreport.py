"""What the link went through during a CLI command: outages, lost and bad frames, reboots and
failsafes, as the UI's link screen shows them, for the text and the JSON of ``run``.

A move that ends COMPLETED through a link that was cut for 2 s is still a result an operator
must be able to judge: the report says what happened on the way, never only that it ended.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from groundstation.link import Link
from groundstation.link.link import LinkListener, LinkState
from protocol import DeviceStatus, Event, EventCode, Frame


class LinkWatch(LinkListener):
    """Counts outages (LOST until frames return) and the device's failsafe events."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._lost_at: float | None = None
        self.outages: list[float] = []  # seconds each outage lasted (an open one: so far)
        self.failsafes = 0  # FAILSAFE_ENTERED events seen
        # DEVICE_STATUS.failsafe_events, first and last: counts those whose EVENT was lost
        self._device_failsafes: tuple[int, int] | None = None

    def on_state(self, state: LinkState, reason: str) -> None:
        now = time.monotonic()
        with self._lock:
            if state == LinkState.LOST and self._lost_at is None:
                self._lost_at = now
            elif state != LinkState.LOST and self._lost_at is not None:
                self.outages.append(now - self._lost_at)
                self._lost_at = None

    def on_frame(self, frame: Frame, t_ns: int) -> None:
        msg = frame.msg
        if isinstance(msg, Event) and msg.code == EventCode.FAILSAFE_ENTERED:
            with self._lock:
                self.failsafes += 1
        elif isinstance(msg, DeviceStatus):
            with self._lock:
                first = (self._device_failsafes or (msg.failsafe_events, 0))[0]
                self._device_failsafes = (first, msg.failsafe_events)

    def summary(self, link: Link) -> dict[str, Any]:
        """The ``link`` section of a report: every count, zero or not."""
        with self._lock:
            outages = list(self.outages)
            if self._lost_at is not None:
                outages.append(time.monotonic() - self._lost_at)
            failsafes = self.failsafes
            if self._device_failsafes is not None:  # a reboot resets it: never below zero
                failsafes = max(failsafes, self._device_failsafes[1] - self._device_failsafes[0])
        stats = link.stats
        snap = stats.snapshot()
        rx: dict[str, Any] = snap["rx"]  # type: ignore[assignment]
        return {"outages": len(outages), "outage_s": round(sum(outages), 3),
                "lost_frames": int(rx["seq_gaps"]), "bad_frames": int(stats.rx_errors),
                "loss_percent": round(float(rx["loss_percent"]), 3),
                "retransmits": stats.retransmits, "command_timeouts": stats.command_timeouts,
                "reboots": stats.reboots, "failsafes": failsafes,
                "command_rtt_ms": stats.command_rtt.summary().mean_ms}


def render_link(summary: dict[str, Any]) -> str:
    """One line: ``link: clean`` or what went wrong, in the order an operator cares about."""
    parts = []
    if summary["outages"]:
        n = summary["outages"]
        parts.append(f"{n} outage{'s' if n > 1 else ''} ({summary['outage_s']:.1f} s)")
    for key, label in (("reboots", "device reboot"), ("failsafes", "failsafe"),
                       ("lost_frames", "frame lost"), ("bad_frames", "bad frame"),
                       ("command_timeouts", "command timeout"), ("retransmits", "retransmit")):
        n = summary[key]
        if n:
            word = label.replace("frame ", "frames ") if n > 1 and label.startswith("frame") \
                else label + ("s" if n > 1 else "")
            parts.append(f"{n} {word}")
    return "  link: " + (", ".join(parts) if parts else "clean (nothing lost, nothing bad)")
