"""Seeded fault injection on the serial link, in each direction, in simulated time.

Faults act at the *receiving* end of the wire, byte by byte, after the byte's 8N1 time on the
wire (so they never change the pacing): a dropped byte is lost, a flipped byte has one random
bit inverted, a duplicated byte is received twice, and a delay adds a fixed extra latency (the
order of bytes is kept: a UART line is a FIFO). A **cut** link loses every byte in both
directions; it is on while the manual switch is on (API ``FaultyLine.cut()``, SIGUSR1 in the CLI) or
while the device time lies in the scheduled window ``[cut_at, cut_at + cut_for)``.

Determinism: each direction has its own ``numpy.random.Generator`` spawned from the fault seed,
and draws exactly four uniforms per byte that reaches it (none while no random fault is
configured), in stream order, so the faults depend only on the seed and the byte stream, not on
how the bytes were chunked, nor on the traffic the other way. Bytes lost to a cut draw nothing.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from .errors import RuntimeConfigError


class FaultDirection(enum.Enum):
    """Which direction the random faults and the delay apply to (a cut is always both)."""

    BOTH = "both"
    TO_DEVICE = "to-device"
    TO_HOST = "to-host"


@dataclass(frozen=True)
class FaultConfig:
    """Link faults. Probabilities are per byte (0 ... 1); times are device time."""

    drop: float = 0.0
    flip: float = 0.0
    dup: float = 0.0
    delay_ms: float = 0.0
    seed: int = 0
    direction: FaultDirection | str = FaultDirection.BOTH
    cut_at_s: float | None = None
    cut_for_s: float | None = None
    """Length of the scheduled cut; ``None`` with ``cut_at_s`` set: cut for good."""

    def __post_init__(self) -> None:
        for name in ("drop", "flip", "dup"):
            p = getattr(self, name)
            if not (0.0 <= p <= 1.0):
                raise RuntimeConfigError(f"fault {name} probability {p}: must be in [0, 1]")
        if not (math.isfinite(self.delay_ms) and self.delay_ms >= 0):
            raise RuntimeConfigError(f"fault delay {self.delay_ms} ms: must be >= 0")
        try:
            object.__setattr__(self, "direction", FaultDirection(self.direction))
        except ValueError:
            raise RuntimeConfigError(
                f"fault direction {self.direction!r}: one of "
                + ", ".join(d.value for d in FaultDirection)) from None
        if self.cut_at_s is not None and self.cut_at_s < 0:
            raise RuntimeConfigError(f"cut-at {self.cut_at_s} s: must be >= 0")
        if self.cut_for_s is not None and self.cut_for_s <= 0:
            raise RuntimeConfigError(f"cut-for {self.cut_for_s} s: must be > 0")
        if self.cut_for_s is not None and self.cut_at_s is None:
            raise RuntimeConfigError("cut-for needs cut-at")

    @property
    def random(self) -> bool:
        return self.drop > 0 or self.flip > 0 or self.dup > 0

    def applies_to(self, direction: FaultDirection) -> bool:
        return self.direction in (FaultDirection.BOTH, direction)


@dataclass
class FaultStats:
    """What one direction's injector did. ``bytes`` counts every byte that reached it."""

    bytes: int = 0
    dropped: int = 0
    flipped: int = 0
    duplicated: int = 0
    delayed: int = 0
    cut: int = 0

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


@dataclass
class _Window:
    start_u: int
    end_u: int | None  # None: open-ended


class Channel:
    """The faults of one direction. Times are line units (see :class:`uart.LineTiming`)."""

    def __init__(self, name: str, *, drop: float, flip: float, dup: float, delay_u: int,
                 rng: np.random.Generator, cut: Callable[[], bool], window: _Window | None,
                 ) -> None:
        self.name = name
        self.stats = FaultStats()
        self._drop, self._flip, self._dup = drop, flip, dup
        self._random = drop > 0 or flip > 0 or dup > 0
        self._delay_u = delay_u
        self._rng = rng
        self._manual_cut = cut
        self._window = window

    def _cut_mask(self, t: np.ndarray) -> np.ndarray | bool:
        """True where a byte completing at time t is lost to a cut (or a scalar)."""
        if self._manual_cut():
            return True
        w = self._window
        if w is None or t[-1] < w.start_u or (w.end_u is not None and t[0] >= w.end_u):
            return False
        mask = t >= w.start_u
        if w.end_u is not None:
            mask &= t < w.end_u
        return mask

    def apply(self, times: Sequence[int], data: bytes) -> tuple[Sequence[int], bytes]:
        """Bytes completing at ``times`` -> the bytes the far end receives, and when."""
        n = len(data)
        if n == 0:
            return times, data
        self.stats.bytes += n
        if not self._random and self._delay_u == 0 and self._window is None \
                and not self._manual_cut():
            return times, data  # the common, fault-free path
        t = np.asarray(times, dtype=np.int64)
        b = np.frombuffer(data, dtype=np.uint8)
        cut = self._cut_mask(t)
        if cut is True:
            self.stats.cut += n
            return [], b""
        if cut is not False:
            keep = ~cut
            self.stats.cut += int(n - keep.sum())
            t, b = t[keep], b[keep]
        if self._random and len(b):
            u = self._rng.random((len(b), 4))
            keep = u[:, 0] >= self._drop
            flips = keep & (u[:, 1] < self._flip)
            dups = keep & (u[:, 3] < self._dup)
            b = b.copy()
            if flips.any():
                bits = np.minimum((u[flips, 2] * 8).astype(np.uint8), 7)
                b[flips] ^= np.left_shift(np.uint8(1), bits).astype(np.uint8)
            reps = keep.astype(np.int64) + dups
            self.stats.dropped += int(len(b) - keep.sum())
            self.stats.flipped += int(flips.sum())
            self.stats.duplicated += int(dups.sum())
            t, b = np.repeat(t, reps), np.repeat(b, reps)
        if self._delay_u and len(b):
            t = t + self._delay_u
            self.stats.delayed += len(b)
        return t.tolist(), b.tobytes()


@dataclass
class LineCounters:
    """Snapshot of both directions plus the cut state, for logs and the API."""

    cut: bool
    to_device: dict[str, int] = field(default_factory=dict)
    to_host: dict[str, int] = field(default_factory=dict)


class FaultyLine:
    """Fault controls and counters of the emulated serial link (``EmulatorServer.link``)."""

    def __init__(self, config: FaultConfig, *, u_per_s: int,
                 now_u: Callable[[], int] | None = None) -> None:
        self.config = config
        self._manual = False
        self._now_u = now_u or (lambda: 0)
        window = None
        if config.cut_at_s is not None:
            start = round(config.cut_at_s * u_per_s)
            end = None if config.cut_for_s is None else start + round(config.cut_for_s * u_per_s)
            window = _Window(start, end)
        self._window = window
        seqs = np.random.SeedSequence(config.seed).spawn(2)
        delay_u = round(config.delay_ms * 1e-3 * u_per_s)

        def make(name: str, direction: FaultDirection, seq: np.random.SeedSequence) -> Channel:
            on = config.applies_to(direction)
            return Channel(
                name, drop=config.drop if on else 0.0, flip=config.flip if on else 0.0,
                dup=config.dup if on else 0.0, delay_u=delay_u if on else 0,
                rng=np.random.default_rng(seq), cut=lambda: self._manual, window=window)

        self.to_device = make("to_device", FaultDirection.TO_DEVICE, seqs[0])
        self.to_host = make("to_host", FaultDirection.TO_HOST, seqs[1])

    def bind_clock(self, now_u: Callable[[], int]) -> None:
        """Let :attr:`is_cut` see the device time (the server does this)."""
        self._now_u = now_u

    def cut(self, on: bool = True) -> None:
        """Cut (True) or restore (False) the link by hand; a scheduled cut still applies."""
        self._manual = bool(on)

    def toggle_cut(self) -> bool:
        """Flip the manual cut (SIGUSR1); returns the new manual state."""
        self._manual = not self._manual
        return self._manual

    @property
    def manual_cut(self) -> bool:
        return self._manual

    @property
    def is_cut(self) -> bool:
        """Cut now, by hand or by the schedule (at the device's current time)."""
        if self._manual:
            return True
        w = self._window
        if w is None:
            return False
        t = self._now_u()
        return t >= w.start_u and (w.end_u is None or t < w.end_u)

    def counters(self) -> LineCounters:
        return LineCounters(cut=self.is_cut, to_device=self.to_device.stats.as_dict(),
                            to_host=self.to_host.stats.as_dict())

    def describe(self) -> str:
        c = self.counters()
        parts = []
        for name, s in (("to-device", c.to_device), ("to-host", c.to_host)):
            parts.append(f"{name}: {s['bytes']} bytes, {s['dropped']} dropped, "
                         f"{s['flipped']} flipped, {s['duplicated']} duplicated, "
                         f"{s['delayed']} delayed, {s['cut']} lost to cuts")
        return "; ".join(parts)
