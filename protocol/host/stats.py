"""Link statistics in the spirit of MAVProxy's ``link`` command.

Frames and bytes each way, the receiver's error counters (shared with the protocol decoder;
reported from the handshake on),
sequence gaps and loss, rates over a sliding window, command round-trip times and the heartbeat
round trip derived from ``HEARTBEAT.echo_time_ms``. Writers are the reader and service threads;
:meth:`LinkStats.snapshot` gives any thread a consistent plain-dict copy.
"""

from __future__ import annotations

import math
import threading
import time
from collections import Counter, deque
from dataclasses import asdict, dataclass

from protocol import DecoderStats
from protocol.framing import ERROR_COUNTERS


@dataclass(frozen=True)
class RttSummary:
    """Round-trip times in milliseconds over the last samples (``count`` of them)."""

    count: int
    last_ms: float | None
    min_ms: float | None
    mean_ms: float | None
    p99_ms: float | None


class RttTracker:
    """Keeps the last ``maxlen`` round-trip samples and summarises them."""

    def __init__(self, maxlen: int = 1000) -> None:
        self._samples: deque[float] = deque(maxlen=maxlen)
        self.total = 0

    def add(self, ms: float) -> None:
        self._samples.append(ms)
        self.total += 1

    def summary(self) -> RttSummary:
        values = sorted(self._samples)
        if not values:
            return RttSummary(0, None, None, None, None)
        # nearest-rank p99: with fewer than 100 samples it is the maximum
        rank = max(0, math.ceil(0.99 * len(values)) - 1)
        return RttSummary(len(values), self._samples[-1], values[0],
                          sum(values) / len(values), values[rank])


class RateMeter:
    """Frames/s and bytes/s over a sliding window of cumulative counter samples."""

    def __init__(self, window_s: float = 2.0) -> None:
        self.window_s = window_s
        self._samples: deque[tuple[float, int, int]] = deque()

    def sample(self, now: float, frames: int, nbytes: int) -> None:
        samples = self._samples
        samples.append((now, frames, nbytes))
        while len(samples) > 2 and now - samples[1][0] >= self.window_s:
            samples.popleft()

    def rates(self) -> tuple[float, float]:
        if len(self._samples) < 2:
            return 0.0, 0.0
        t0, f0, b0 = self._samples[0]
        t1, f1, b1 = self._samples[-1]
        dt = t1 - t0
        if dt <= 0:
            return 0.0, 0.0
        return (f1 - f0) / dt, (b1 - b0) / dt


class LinkStats:
    """Counters of one link. ``rx`` is the decoder's own :class:`DecoderStats` object."""

    def __init__(self, rx: DecoderStats, window_s: float = 2.0) -> None:
        self._lock = threading.Lock()
        self.rx = rx
        self.rx_by_type: Counter[str] = Counter()
        self.tx_by_type: Counter[str] = Counter()
        self.tx_frames = 0
        self.tx_bytes = 0
        self.retransmits = 0
        self.command_timeouts = 0
        self.link_lost_events = 0
        self.reboots = 0
        self.command_rtt = RttTracker()
        self.heartbeat_rtt = RttTracker()
        self._rx_rate = RateMeter(window_s)
        self._tx_rate = RateMeter(window_s)
        self.started = time.monotonic()
        self._base: dict[str, int] = {}

    def rebase(self) -> None:
        """Count receive errors from now on (the handshake): what a device sent before the
        session (say while nobody read the port and its buffer overflowed) is not the link's
        fault. ``rx`` itself keeps the decoder's raw totals. Frames and bytes are not rebased:
        they stay totals, as ``by_type`` is, so the two always add up."""
        self._base = {k: v for k, v in self.rx.as_dict().items()
                      if k not in ("frames", "bytes")}

    def rx_session(self) -> dict[str, int]:
        """The decoder's counters since :meth:`rebase`."""
        raw = self.rx.as_dict()
        return {k: v - self._base.get(k, 0) for k, v in raw.items()}

    # --- writers ------------------------------------------------------------------------------

    def count_rx(self, name: str) -> None:
        self.rx_by_type[name] += 1

    def count_tx(self, name: str, nbytes: int, retransmit: bool) -> None:
        with self._lock:
            self.tx_frames += 1
            self.tx_bytes += nbytes
            self.tx_by_type[name] += 1
            if retransmit:
                self.retransmits += 1

    def sample_rates(self, now: float | None = None) -> None:
        now = time.monotonic() if now is None else now
        with self._lock:
            self._rx_rate.sample(now, self.rx.frames, self.rx.bytes)
            self._tx_rate.sample(now, self.tx_frames, self.tx_bytes)

    def add_command_rtt(self, ms: float) -> None:
        with self._lock:
            self.command_rtt.add(ms)

    def add_heartbeat_rtt(self, ms: float) -> None:
        with self._lock:
            self.heartbeat_rtt.add(ms)

    # --- readers ------------------------------------------------------------------------------

    @property
    def loss_percent(self) -> float:
        """Frames missing by sequence number as a share of frames expected (this session)."""
        rx = self.rx_session()
        expected = rx["frames"] + rx["seq_gaps"]
        return 100.0 * rx["seq_gaps"] / expected if expected else 0.0

    @property
    def rx_errors(self) -> int:
        """Bad frames received this session (CRC, framing, length, unknown id, version)."""
        rx = self.rx_session()
        return sum(rx[name] for name in ERROR_COUNTERS)

    def snapshot(self) -> dict[str, object]:
        """A plain, JSON-serialisable copy of every counter."""
        with self._lock:
            rx_fps, rx_bps = self._rx_rate.rates()
            tx_fps, tx_bps = self._tx_rate.rates()
            return {
                "uptime_s": time.monotonic() - self.started,
                "rx": {**self.rx_session(), "errors": self.rx_errors,
                       "loss_percent": self.loss_percent, "frames_per_s": rx_fps,
                       "bytes_per_s": rx_bps, "by_type": dict(self.rx_by_type)},
                "tx": {"frames": self.tx_frames, "bytes": self.tx_bytes,
                       "retransmits": self.retransmits, "frames_per_s": tx_fps,
                       "bytes_per_s": tx_bps, "by_type": dict(self.tx_by_type)},
                "command_timeouts": self.command_timeouts,
                "link_lost_events": self.link_lost_events,
                "reboots": self.reboots,
                "command_rtt": asdict(self.command_rtt.summary()),
                "heartbeat_rtt": asdict(self.heartbeat_rtt.summary()),
            }
