"""The lockstep rule of accelerated emulators (SPEC section 7, capability LOCKSTEP).

Faster than real time, the device's clock must not run more than ``window`` (100 ms) ahead of
the latest ``HEARTBEAT.echo_time_ms`` from the host, i.e. of the device time the host has shown
it has seen, unless no valid host frame has arrived for ``host_gone`` (1 s) of *wall* time:
then the host is gone, and the device must run on so that its failsafe can trigger.

It is decided before each servo period: a period may run if it *starts* at most ``window``
after the echo. The firmware stamps what it sends with the period's start, so no frame carries
a time more than ``window`` past the echo, and the frame stamped exactly echo + window still
gets out: a host that echoes every 100 ms of device time it has seen (SPEC section 7's wording)
then never waits for it. (Checking the period's *end* instead would stall such a host every
window until its 100 ms wall-clock heartbeat: measured, max mode fell to about 1x.)

Before the first valid host frame the device is held at t = 0, as simulators hold their
lockstep for the first controller frame: an accelerated device with no host would otherwise run
free and fill the line with stale frames that a host opening the port later must wade through.
Its clock does not run at all then, not even for bytes in flight: host bytes that arrive are
taken in at the held instant (``LinkEngine.deliver_held``, called by the server while
:attr:`Lockstep.holding`), and the first valid frame among them starts the clock, whose first
period parses it. (Running periods for bytes in flight here, as below, let a HELLO arriving in
pieces creep the held clock on, and one read just after the server had decided to wait was never
taken in: the device waited for a frame it already had.)

Two refinements keep the rule live (both bounded, both documented in the server):

- *Anchor without an echo*: before the host's first HEARTBEAT (just after HELLO), the anchor is
  the device time at which the host's latest valid frame arrived.
- *Bytes in flight*: while host bytes are on their way (line queue, wire, FIFO, or handed over
  but not yet parsed), periods may run until they are parsed. Otherwise a device that is ahead of
  a stale echo (a reconnecting host, or a link that was cut) could never parse the HELLO or
  HEARTBEAT that would bring the echo forward. Each host frame buys at most its own wire time
  plus one servo period.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from protocol.timing import LOCKSTEP_HOST_GONE_MS, LOCKSTEP_WINDOW_MS, u32_signed

HOST_GONE_S: float = LOCKSTEP_HOST_GONE_MS / 1000
"""Long enough that a host paused by its own scheduler or garbage collector is waited for, as
software-in-the-loop simulators wait for their controller; 250 ms mis-fired under CPU load
(a UI test saw a failsafe at 10x). A host that has really gone is noticed within 1 s."""


@dataclass
class LockstepStats:
    stalls: int = 0  # times a period was held back by the window
    escapes: int = 0  # times the host was declared gone while the device was held

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


class Lockstep:
    """Decides whether the next servo period may run, given the host's echo."""

    def __init__(self, *, enabled: bool, window_ms: int = LOCKSTEP_WINDOW_MS,
                 host_gone_s: float = HOST_GONE_S) -> None:
        self.enabled = enabled
        self.window_ms = window_ms
        self.host_gone_s = host_gone_s
        self.stats = LockstepStats()
        self._last_frame_wall: float | None = None
        self._last_frame_device_ms: int | None = None
        self._stalled = False

    def note_host_frame(self, wall: float, device_ms: int) -> None:
        """A valid host frame reached the device at device time ``device_ms``."""
        self._last_frame_wall = wall
        self._last_frame_device_ms = device_ms

    def forget_host(self) -> None:
        """The host went away for certain (a TCP client closed)."""
        self._last_frame_wall = None

    def host_alive(self, now: float) -> bool:
        t = self._last_frame_wall
        return t is not None and now - t < self.host_gone_s

    def host_gone_at(self) -> float | None:
        """Wall time at which the host will count as gone (None if it already does)."""
        t = self._last_frame_wall
        return None if t is None else t + self.host_gone_s

    @property
    def holding(self) -> bool:
        """Held at t = 0: the rule is in force and no valid host frame has arrived yet."""
        return self.enabled and self._last_frame_device_ms is None

    @property
    def stalled(self) -> bool:
        return self._stalled

    def blocks(self, now: float, device_ms: int, echo_ms: int | None,
               bytes_in_flight: bool) -> bool:
        """True if the servo period starting at ``device_ms`` must wait for the host."""
        block = self._blocks(now, device_ms, echo_ms, bytes_in_flight)
        if self._last_frame_device_ms is None:
            return block  # held at t = 0 for the first host frame: neither stall nor escape
        if block and not self._stalled:
            self.stats.stalls += 1
        elif self._stalled and not block and not self.host_alive(now):
            self.stats.escapes += 1
        self._stalled = block
        return block

    def _blocks(self, now: float, device_ms: int, echo_ms: int | None,
                bytes_in_flight: bool) -> bool:
        if not self.enabled:
            return False
        if self._last_frame_device_ms is None:
            return True  # no host frame yet: held at t = 0 (SPEC section 7), no stale flood
        if bytes_in_flight:
            return False
        if not self.host_alive(now):
            return False
        anchor = echo_ms if echo_ms is not None else self._last_frame_device_ms
        if anchor is None:
            return False
        return u32_signed(device_ms, anchor) > self.window_ms
