"""Host heartbeats (SPEC §7): every 100 ms of wall time and every step of device time seen.

``time_ms`` is the host's own clock (ms since the link opened); ``echo_time_ms`` the latest
device ``time_ms`` seen. An accelerated emulator (capability LOCKSTEP) may not run its clock
more than 100 ms ahead of the latest echo, so the echo paces the emulator: the host session
calls :meth:`HeartbeatService.after_chunk` at the end of each chunk fed to it (on the Link's
reader thread) so a heartbeat leaves as soon as the device clock has advanced a step, without
a thread hop. Besides the SPEC's heartbeat per 100 ms of device
time, an accelerated device gets one per 50 ms: the echo then never lags the device's 100 ms
allowance by a whole round trip (measured against the emulator at ``--speedup max``: about
30-45x real time with 50 ms, 28-36x with 100 ms). A real-time device gets no extra frames.

An accelerated device whose clock has stopped at the window's edge is waiting for our echo: if
the heartbeat that carried it was lost, the device would wait the full 100 ms for the next one,
and a run of losses would reach the device's "host gone" rule (SPEC §7), after which it runs
free, fills the host buffer and may enter failsafe. So while its clock runs slower than ours
(held back: it only creeps a period per host frame it parses), such a device gets one every
20 ms (the service tick). "Slower" has a tolerance (SPEC §7, protocol 1.1): less than half of
our time since the last heartbeat, so jitter alone never triggers it; and a 1.1 device that
does not advertise LOCKSTEP never gets these extra heartbeats. Measured on a link losing 1 %
of bytes both ways at ``--speedup max``: the 100-command lossy-link test ran in about 3 s
instead of 6-8 s, with no lockstep releases.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from protocol import Heartbeat, Message, u32, u32_after, u32_diff
from protocol.timing import HEARTBEAT_PERIOD_MS, LOCKSTEP_STALL_MS, LOCKSTEP_STEP_MS, U32_HALF

HEARTBEAT_PERIOD_S = HEARTBEAT_PERIOD_MS / 1000
DEVICE_PERIOD_MS = HEARTBEAT_PERIOD_MS
STALL_PERIOD_S = LOCKSTEP_STALL_MS / 1000


class HeartbeatService:
    """Decides when to send a HEARTBEAT and builds it; thread-safe."""

    def __init__(self, send: Callable[[Message, int], object], *,
                 period_s: float = HEARTBEAT_PERIOD_S, lockstep_step_ms: int = LOCKSTEP_STEP_MS,
                 stall_period_s: float = STALL_PERIOD_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._send = send
        self.period_s = period_s
        self.stall_period_s = stall_period_s
        self.lockstep_step_ms = lockstep_step_ms
        self._clock = clock
        self._t0 = clock()
        self._lock = threading.Lock()
        self._last_wall = float("-inf")
        self._echo: int = 0  # latest device time_ms seen (0 before any, as the SPEC says)
        self._echo_sent: int | None = None
        self.enabled = False
        self.sent = 0
        self.accelerated = False  # the device clock has been seen running ahead of ours
        # False for a 1.1 device that does not advertise LOCKSTEP: then the lockstep host
        # rules never apply (a 1.0 device advertised it even at 1x: its clock decides)
        self.lockstep_possible = True
        self._first: tuple[float, int] | None = None  # (wall, device ms) of the first time seen

    def host_time_ms(self) -> int:
        return u32(round((self._clock() - self._t0) * 1000))

    @property
    def echo_time_ms(self) -> int:
        return self._echo

    def device_time(self, time_ms: int) -> None:
        """Record a device time seen on the link."""
        self._echo = time_ms

    def reset_device_time(self) -> None:
        """The device rebooted: its clock starts again."""
        with self._lock:
            self._echo = 0
            self._echo_sent = None
            self.accelerated = False
            self._first = None

    def after_chunk(self) -> None:
        """Reader thread, after each chunk: send at once if the device clock moved enough.

        Always after 100 ms of device time (SPEC §7); after the shorter lockstep step only
        while the device clock runs faster than the host's (an accelerated emulator), so a
        real-time device on a slow UART gets no extra frames.
        """
        if not self.enabled:
            return
        if not self.accelerated and self.lockstep_possible:
            self._check_accelerated()
        advanced = self._advanced()
        if advanced is None:
            self.send_now()
            return
        if advanced >= U32_HALF:  # the clock went backwards (a reboot): start again
            self.send_now()
            return
        if advanced >= DEVICE_PERIOD_MS:  # SPEC §7: every 100 ms of device time seen
            self.send_now()
            return
        if advanced < self.lockstep_step_ms:
            return
        wall_ms = (self._clock() - self._last_wall) * 1e3
        if advanced > 1.25 * wall_ms:  # accelerated: the shorter step keeps it from stalling
            self.send_now()

    def _advanced(self) -> int | None:
        """Device ms seen since the echo of the last heartbeat, modulo 2^32 (None: none sent)."""
        sent = self._echo_sent
        return None if sent is None else u32_diff(self._echo, sent)

    def _check_accelerated(self) -> None:
        """Since the first device time seen, has the device clock gained on ours by half as
        much again plus 200 ms? Never at real time, whatever the jitter; at 2x within 0.4 s."""
        now = self._clock()
        if self._first is None:
            if self._echo:  # 0: no device time seen yet
                self._first = (now, self._echo)
            return
        wall0, echo0 = self._first
        gained = u32_diff(self._echo, echo0)
        if u32_after(self._echo, echo0) and gained > 1.5 * (now - wall0) * 1e3 + 200:
            self.accelerated = True

    def tick(self) -> None:
        """Service thread: send if a wall-clock period passed since the last heartbeat (the
        shorter stall period for an accelerated device whose clock has stopped or crawls)."""
        if not self.enabled:
            return
        elapsed = self._clock() - self._last_wall
        period = self.period_s
        if self.accelerated:
            # held back, the device clock runs slower than ours (it may still creep a period
            # per host frame that is parsed, even a corrupted one)
            # with a tolerance (SPEC §7): less than half our time, so jitter never counts
            advanced = self._advanced()
            if (advanced is not None and advanced < 0.5 * elapsed * 1e3
                    and elapsed >= self.stall_period_s - 1e-6):
                period = self.stall_period_s
        if elapsed >= period - 1e-6:
            self.send_now()

    def send_now(self) -> None:
        with self._lock:
            echo = self._echo
            self._echo_sent = echo
            self._last_wall = self._clock()
            msg = Heartbeat(time_ms=self.host_time_ms(), echo_time_ms=echo, state=0, flags=0)
            self.sent += 1
            # sent under the lock so heartbeats leave in the order their echoes were taken
            self._send(msg, 0)
