"""EmulatorServer: the emulated board served on a pty (or TCP), stepped in a background thread.

Time. The device's clock is the only clock of the simulation. The server runs one servo period
(10 ms of device time) at a time, when all of these allow it:

- **pacing**: with a speed-up factor X (1 = real time), device time t is due at wall time
  ``t / X`` after the start; a period runs when its *start* is due, and the bytes it sends are
  written to the port when the simulated time at which each reaches the host is due, a frame
  at a time (when a frame's delimiter is due, with every byte due by then). ``max`` has no
  pacing (its bytes are written once the host acts on them: see ``_output_wanted``). After
  any stall the mapping is rebased to "now" instead of catching up in a burst.
- **lockstep** (accelerated modes, SPEC section 7): see :mod:`.lockstep`.
- **back-pressure** (accelerated modes only): while the host is alive (a valid frame within
  1 s of wall time) and the host buffer is half full because the host does not read fast
  enough, the clock waits for the port instead of dropping bytes. In real time, or once the host
  has gone, bytes that find the 4 KiB host buffer full are dropped and counted
  (``out.dropped_full``), so the device never waits for a host that will not read.
- **hold** (tests): :meth:`EmulatorServer.hold_at` stops the clock at a given device time until
  :meth:`EmulatorServer.release`, e.g. to place a command at an exact device time.

Nothing is unbounded: the line queue towards the device holds 4 KiB (then the port is not read,
and the host's writes block in the kernel), the RX FIFO 16 bytes, the host buffer 4 KiB.

Host bytes join the line in the period that ran last (they were read while it was the latest),
so the firmware parses them at the start of the next period it runs, as a board parses bytes at
the period boundary after they arrive; in any mode their effect depends only on the order of
bytes and periods, never on the wall clock. A new TCP client gets a fresh link:
nothing left on the line either way, and its first byte is the start of a frame. A pty cannot
tell when a client opens it: the client may get a partial first frame (COBS resynchronises).
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import logging
import math
import os
import selectors
import threading
from collections.abc import Callable
from typing import Any

from protocol import Capability
from protocol.timing import LOCKSTEP_STEP_MS, u32_signed

from .clock import (
    PERIOD_MS,
    PaceClock,
    RealtimeFactorMeter,
    Speedup,
    describe_speedup,
    parse_speedup,
)
from .engine import DeviceLike, LinkEngine
from .errors import PortClosed, RuntimeConfigError, ServerStateError
from .faults import FaultConfig, FaultyLine
from .lockstep import Lockstep
from .outqueue import OUT_QUEUE_LIMIT
from .port import Port
from .pty_port import PtyPort
from .tcp_port import TcpPort
from .uart import LineTiming

log = logging.getLogger("firmware_emulator.server")

READ_CHUNK = 4096


def host_buffer_bytes(baud: int) -> int:
    """The host-side buffer: at least 0.25 s of line time, so a descheduled server thread that
    catches up several servo periods at once does not drop bytes at fast baud rates (4 KiB is
    only 44 ms at 921600)."""
    return max(OUT_QUEUE_LIMIT, baud // 10 // 4)
IO_INTERVAL_S = 0.001
"""How often the port is serviced while paced periods run back to back (catching up)."""
UNPACED_WRITE_MAX_S = 0.004
"""Unpaced, the longest that queued bytes wait for a write (see _output_wanted): under lockstep
the host's echoes bring a write every cycle of the window anyway, well within this."""
DUE_SLACK_S = 20e-6
"""A wake-up for a byte's due time comes this much after it, so that the due time computed back
from the wall clock (truncated to a line unit) is not a hair short of it."""


class Blocked(enum.Enum):
    """Why the next servo period does not run yet."""

    PACING = "pacing"
    LOCKSTEP = "lockstep"
    BACKPRESSURE = "backpressure"
    HOLD = "hold"


LOCKSTEP_BIT = int(Capability.LOCKSTEP)


def _default_device(config: Any) -> DeviceLike:
    from firmware_emulator.device import Device  # the firmware, by another module's owner

    return Device(config)


def _default_config() -> Any:
    from firmware_emulator.config import EmulatorConfig

    return EmulatorConfig()


class EmulatorServer:
    """The emulated board on a serial port, for the CLI, the tests and the ground station.

    ``start()`` returns the pty path (or the ``socket://`` URL with ``tcp_port``) to give pyserial.
    ``device`` is the firmware (read it from other threads only for monitoring), ``link`` the
    fault controls and counters. Use it as a context manager to stop it for sure.
    """

    def __init__(self, config: Any = None, *, baud: int = 115200,
                 speedup: Speedup | str = 1.0, tcp_port: int | None = None,
                 faults: FaultConfig | None = None, isr_interval_us: float = 100.0,
                 lockstep: bool = True, out_limit: int | None = None,
                 device_factory: Callable[[Any], DeviceLike] | None = None) -> None:
        self.config = _default_config() if config is None else config
        if getattr(self.config, "transport", "wire") != "wire":
            raise RuntimeConfigError("serving needs config.transport='wire' (bytes on a UART)")
        self.speedup: Speedup = parse_speedup(speedup)
        self.timing = LineTiming(baud)
        self.faults = faults or FaultConfig()
        self.tcp_port = tcp_port
        self._clock = PaceClock(self.speedup)
        self._lockstep = Lockstep(enabled=lockstep and self._clock.accelerated)
        # DEVICE_INFO advertises LOCKSTEP exactly when the rule is in force (SPEC section 7):
        # decided here, before the device boots, and fixed for its life.
        caps = getattr(self.config, "capabilities", None)
        if caps is not None and dataclasses.is_dataclass(self.config):
            caps = caps | LOCKSTEP_BIT if self._lockstep.enabled else caps & ~LOCKSTEP_BIT
            self.config = dataclasses.replace(self.config, capabilities=caps)
        self.device: DeviceLike = (device_factory or _default_device)(self.config)
        self.link = FaultyLine(self.faults, u_per_s=self.timing.u_per_s)
        self._engine = LinkEngine(self.device, self.timing, self.link,
                                  isr_interval_us=isr_interval_us,
                                  out_limit=out_limit or host_buffer_bytes(baud),
                                  on_host_frame=self._on_host_frame)
        self.link.bind_clock(self._engine.now_u)
        self._meter = RealtimeFactorMeter()
        self._port: Port | None = None
        self.address: str | None = None
        self._thread: threading.Thread | None = None
        self._stop = False
        self._error: BaseException | None = None
        self._cond = threading.Condition()
        self._waiters = 0
        self._hold_ms: int | None = None
        self.blocked: Blocked | None = None
        self.rx_bytes_read = 0
        self.dropped_no_host = 0
        self._skip_partial = False
        self._wake_r = self._wake_w = -1  # a self-pipe that wakes the clock thread (start())
        self._armed: dict[int, int] = {}
        self._listen_fd: int | None = None
        self._resync = False  # the clock was held back: rebase pacing before the next period
        self._escapes_logged = 0
        self._written_wall = -math.inf  # when the port was last written
        self.port_writes = 0
        self._wrote_whole_frames = False  # the latest write ended with a frame's delimiter
        # wall seconds spent waiting, by reason (where a served emulator's time goes)
        self.blocked_s: dict[str, float] = {b.value: 0.0 for b in Blocked}
        self.blocked_waits: dict[str, int] = {b.value: 0 for b in Blocked}

    # --- life cycle ------------------------------------------------------------------------

    def start(self) -> str:
        """Open the port and run the clock in a background thread; returns the address."""
        if self._thread is not None or self._stop:
            raise ServerStateError("a server starts once")
        self._port = TcpPort(self.tcp_port) if self.tcp_port is not None else PtyPort()
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self.address = self._port.address
        self._thread = threading.Thread(target=self._run, name="emulator-clock", daemon=True)
        self._thread.start()
        log.info("serving on %s: %d baud, speed-up %s, lockstep %s", self.address,
                 self.timing.baud, describe_speedup(self.speedup),
                 "on" if self._lockstep.enabled else "off")
        return self.address

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the clock, close the port; safe to call twice."""
        self._stop = True
        self._wake()
        t = self._thread
        if t is not None and t.is_alive() and t is not threading.current_thread():
            t.join(timeout)
        if self._port is not None:
            self._port.close()
            self._port = None
            log.info("stopped: %s", self.summary())
        if t is None or not t.is_alive():  # else the thread still selects on the pipe
            for fd in (self._wake_r, self._wake_w):
                if fd >= 0:
                    with contextlib.suppress(OSError):
                        os.close(fd)
            self._wake_r = self._wake_w = -1

    def __enter__(self) -> EmulatorServer:
        if self._thread is None:
            self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    @property
    def error(self) -> BaseException | None:
        """The exception that ended the clock thread, if any."""
        return self._error

    # --- controls for tests and tools ------------------------------------------------------

    def hold_at(self, time_ms: int) -> None:
        """Stop the clock once the device time reaches ``time_ms`` (until :meth:`release`)."""
        self._hold_ms = time_ms
        self._wake()

    def release(self) -> None:
        self._hold_ms = None
        self._wake()

    @property
    def held(self) -> bool:
        return self.blocked is Blocked.HOLD

    def wait_for(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Wait until ``predicate()`` holds (checked after every period and state change)."""
        with self._cond:
            self._waiters += 1
            try:
                return self._cond.wait_for(
                    lambda: predicate() or self._error is not None or not self.running, timeout
                ) and predicate()
            finally:
                self._waiters -= 1

    def wait_held(self, timeout: float = 5.0) -> bool:
        return self.wait_for(lambda: self.held, timeout)

    def wait_device_time(self, time_ms: int, timeout: float = 5.0) -> bool:
        return self.wait_for(lambda: self.device.time_ms >= time_ms, timeout)

    # --- figures ----------------------------------------------------------------------------

    @property
    def real_time_factor(self) -> float:
        """Device seconds per wall second since start."""
        return self._meter.factor

    @property
    def lockstep(self) -> Lockstep:
        return self._lockstep

    @property
    def engine(self) -> LinkEngine:
        return self._engine

    def stats(self) -> dict[str, Any]:
        e = self._engine
        return {
            "address": self.address,
            "baud": self.timing.baud,
            "speedup": describe_speedup(self.speedup),
            "device_time_s": self.device.tick * 1e-4,
            "wall_s": self._meter.wall_s,
            "real_time_factor": self._meter.factor,
            "periods": e.periods,
            "uart": e.stats.as_dict(),
            "host_buffer": {"written": e.out.written, "writes": self.port_writes,
                            "dropped_full": e.out.dropped,
                            "dropped_no_host": self.dropped_no_host, "queued": len(e.out)},
            "lockstep": {"enabled": self._lockstep.enabled, **self._lockstep.stats.as_dict(),
                         "clock_rebases": self._clock.rebases},
            "blocked_s": dict(self.blocked_s),
            "blocked_waits": dict(self.blocked_waits),
            "link": {"cut": self.link.is_cut, "to_device": self.link.to_device.stats.as_dict(),
                     "to_host": self.link.to_host.stats.as_dict()},
        }

    def summary(self) -> str:
        s = self.stats()
        u, hb, ls = s["uart"], s["host_buffer"], s["lockstep"]
        return (f"device time {s['device_time_s']:.2f} s in {s['wall_s']:.2f} s wall "
                f"({s['real_time_factor']:.1f}x); rx {u['rx_port_bytes']} bytes read, "
                f"{u['rx_delivered']} delivered, {u['rx_overruns']} FIFO overruns; tx "
                f"{u['tx_wire_bytes']} bytes, {hb['dropped_full']} dropped (host buffer full), "
                f"{hb['dropped_no_host']} dropped (no client); lockstep stalls {ls['stalls']}, "
                f"escapes {ls['escapes']}; faults: {self.link.describe()}")

    # --- the clock thread -------------------------------------------------------------------

    def _wake(self) -> None:
        if self._wake_w >= 0:
            with contextlib.suppress(OSError):
                os.write(self._wake_w, b"\x00")

    def _notify(self) -> None:
        if self._waiters:
            with self._cond:
                self._cond.notify_all()

    def _on_host_frame(self, device_ms: int) -> None:
        self._lockstep.note_host_frame(self._clock.now(), device_ms)

    def _run(self) -> None:
        sel = selectors.DefaultSelector()
        try:
            sel.register(self._wake_r, selectors.EVENT_READ, "wake")
            port = self._port
            assert port is not None
            self._listen_fd = port.listen_fileno()
            if self._listen_fd is not None:
                sel.register(self._listen_fd, selectors.EVENT_READ, "listen")
            self._loop(sel, port)
        except BaseException as exc:  # the thread must report, not vanish
            self._error = exc
            if getattr(exc, "report", None) is not None:  # an emulated chip's fault report
                log.error("emulator stopped: %s", exc)
            else:
                log.exception("emulator clock stopped by an error")
        finally:
            sel.close()
            self._stop = True
            with self._cond:
                self._cond.notify_all()

    def _sim_s(self) -> float:
        return self.device.tick * 1e-4

    def advance(self, now: float | None = None) -> Blocked | None:
        """One decision of the clock: run the next servo period, or take in the host bytes
        that reach a device held at t = 0 (SPEC section 7; no period runs for them), and return
        None; or return why neither can happen yet.

        The clock thread calls this between servicing the port; a server that was never
        started can be driven with it in memory, host bytes given to ``engine.feed_host``.
        """
        clock, engine = self._clock, self._engine
        now = clock.now() if now is None else now
        why = self._blocked(now)
        if why is Blocked.LOCKSTEP and self._lockstep.holding and engine.bytes_in_flight:
            engine.deliver_held()  # may hold the first valid host frame: then the clock starts
            self._notify()
            return None
        if why is not None:
            if why is not Blocked.PACING:
                self._resync = True
            if self.blocked is not why:
                self.blocked = why
                self._notify()
            return why
        if self._lockstep.stats.escapes != self._escapes_logged:
            self._escapes_logged = self._lockstep.stats.escapes
            log.info("no valid host frame for %.0f ms of wall time at device time "
                     "%.3f s: lockstep released", self._lockstep.host_gone_s * 1000,
                     self.device.time_ms / 1000)
        if self._resync:
            clock.rebase(self._sim_s(), now)
            self._resync = False
        else:
            clock.catch_up(self._sim_s(), now)
        self.blocked = None
        engine.step()
        self._meter.add(PERIOD_MS * 1e-3)
        self._notify()
        return None

    def _loop(self, sel: selectors.BaseSelector, port: Port) -> None:
        clock = self._clock
        clock.rebase(self._sim_s(), clock.now())
        self._meter.restart()
        next_io = 0.0
        while not self._stop:
            now = clock.now()
            if now >= next_io:
                # Unpaced, serve the port every period: host bytes are taken in at once, and
                # the host sees the device's time (and answers with its echo) before the
                # lockstep window runs out; writes that nothing waits for are gathered
                self._service(sel, port, now,
                              write=not clock.unpaced or self._output_wanted(now))
                next_io = now if clock.unpaced else now + IO_INTERVAL_S
            why = self.advance(now)
            if why is None:
                continue
            next_io = 0.0
            if self._service(sel, port, now):
                # Bytes read after the decision may lift it (bytes in flight, the hold at
                # t = 0): decide again. Waiting instead left a held device waiting for ever
                # for a HELLO it had already read.
                continue
            self._wait(sel, port, why, now)

    def _blocked(self, now: float) -> Blocked | None:
        dev, engine = self.device, self._engine
        hold = self._hold_ms
        if hold is not None and dev.time_ms >= hold:
            return Blocked.HOLD
        if self._lockstep.blocks(now, dev.time_ms, dev.host_echo_time_ms,
                                 engine.bytes_in_flight):
            return Blocked.LOCKSTEP
        if (self._clock.accelerated and len(engine.out) > engine.out.limit // 2
                and self._port is not None and self._port.connected
                and self._lockstep.host_alive(now)):
            return Blocked.BACKPRESSURE
        if not self._clock.unpaced and now < self._clock.wall_at(self._sim_s()):
            return Blocked.PACING
        return None

    def _arm(self, sel: selectors.BaseSelector, fd: int | None, events: int) -> None:
        """Watch ``fd`` for exactly ``events`` (0: not at all); forgets a replaced descriptor."""
        for old in [f for f in self._armed if f != fd and f != self._listen_fd]:
            with contextlib.suppress(KeyError, ValueError, OSError):
                sel.unregister(old)
            del self._armed[old]
        if fd is None:
            return
        current = self._armed.get(fd, 0)
        if events == current:
            return
        if current and events:
            sel.modify(fd, events, "data")
        elif events:
            sel.register(fd, events, "data")
        else:
            sel.unregister(fd)
        if events:
            self._armed[fd] = events
        else:
            self._armed.pop(fd, None)

    def _output_wanted(self, now: float) -> bool:
        """Unpaced: whether the bytes queued should go to the port now, or may wait for the
        next period. Each write costs the served loop some 5-10 % of a period (the tty layer's
        work, and the host it wakes), and under lockstep the host acts on the device's time
        only when it has seen it pass the latest echo by LOCKSTEP_STEP_MS (SPEC section 7: its
        next HEARTBEAT). So the period that passes that mark is written at once (what a period
        queued carries its start's time), and the next one too if the first write stopped
        inside a frame (the frame carrying the time may end there); else bytes wait, until
        the device reaches the window's edge, where it waits and so writes everything, or
        for UNPACED_WRITE_MAX_S of wall time (a command's answer)."""
        if now - self._written_wall >= UNPACED_WRITE_MAX_S or not self._lockstep.enabled:
            return True
        echo = self.device.host_echo_time_ms
        if echo is None:
            return True
        ahead = u32_signed(self.device.time_ms - PERIOD_MS, echo) - LOCKSTEP_STEP_MS
        if ahead < 0:
            return False
        return ahead < PERIOD_MS or (ahead < 2 * PERIOD_MS and not self._wrote_whole_frames)

    def _service(self, sel: selectors.BaseSelector, port: Port, now: float, *,
                 write: bool = True) -> bool:
        """Accept clients, read host bytes, write due bytes (unless ``write`` is False); True
        if host bytes were read."""
        engine = self._engine
        if self._listen_fd is not None and port.accept():
            engine.fresh_link()
            self._lockstep.forget_host()
            self._skip_partial = True
        read = False
        try:
            room = engine.rx.room
            while room > 0:
                want = min(room, READ_CHUNK)
                data = port.read(want)
                if not data:
                    break
                engine.feed_host(data)
                read = True
                self.rx_bytes_read += len(data)
                room -= len(data)
                if len(data) < want:  # the port had no more: a second look would find none
                    break
            if write:
                self._write_due(port, now)
        except PortClosed as exc:
            log.info("link closed: %s", exc)
            self._arm(sel, None, 0)
            port.drop_client()
            engine.fresh_link()
            self._lockstep.forget_host()
        return read

    def _write_due(self, port: Port, now: float) -> None:
        out = self._engine.out
        if not len(out):
            return
        if self._clock.unpaced:
            out.promote(None)
        else:
            due_s = min(self._clock.sim_at(now), self._sim_s())
            out.promote(self.timing.from_s(due_s))
        ready = out.ready
        if ready and self._skip_partial:
            # A new client starts at a frame boundary: drop the rest of the frame the UART was
            # sending when it connected.
            end = ready.find(0)
            n = len(ready) if end < 0 else end + 1
            self.dropped_no_host += n
            out.consume(n)
            self._skip_partial = end < 0
        if not ready:
            return
        if not port.connected:
            self.dropped_no_host += len(ready)
            out.consume(len(ready))
            return
        n = port.write(ready)
        self._written_wall = now
        self.port_writes += 1
        self._wrote_whole_frames = n == len(ready) and ready[-1] == 0
        if n:
            out.consume(n)

    def _wait(self, sel: selectors.BaseSelector, port: Port, why: Blocked,
              now: float) -> None:
        engine, clock = self._engine, self._clock
        deadline = math.inf
        if why is Blocked.PACING:
            deadline = clock.wall_at(self._sim_s())
        elif why in (Blocked.LOCKSTEP, Blocked.BACKPRESSURE):
            gone = self._lockstep.host_gone_at()
            if gone is not None:
                deadline = gone
        out = engine.out
        if not clock.unpaced and len(out) > len(out.ready):
            # wake when the next frame's last byte is due, not for every byte: a frame is of
            # no use to the host before its delimiter, so it gets each frame in one write, as
            # soon as the frame is whole (the bytes' due times are the UART model's, unchanged)
            due = out.next_end_due()
            if due is not None:
                deadline = min(deadline, clock.wall_at(self.timing.to_s(due)) + DUE_SLACK_S)
        events = 0
        if engine.rx.room > 0:
            events |= selectors.EVENT_READ
        if out.ready and port.connected:
            events |= selectors.EVENT_WRITE
        self._arm(sel, port.data_fileno(), events)
        t0 = clock.now()
        timeout = None if deadline == math.inf else max(0.0, deadline - t0)
        ready = sel.select(timeout)
        self.blocked_s[why.value] += clock.now() - t0
        self.blocked_waits[why.value] += 1
        for key, _ in ready:
            if key.data == "wake":
                with contextlib.suppress(BlockingIOError):
                    while os.read(self._wake_r, 4096):
                        pass


__all__ = ["Blocked", "EmulatorServer"]
