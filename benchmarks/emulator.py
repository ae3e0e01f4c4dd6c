"""Emulator: real-time factor of the 100 us lockstep during a move, in-process and served.

- **one robot in-process**: ``Device.advance()`` one servo period (100 ticks of 100 us) at a
  time with the wire transport, as the server drives it: the firmware encodes every frame and
  the benchmark drains its TX buffer like a UART would (and throws the bytes away), feeding a
  HEARTBEAT every 100 ms so failsafe never ends the move. The robot is calibrated, then driving
  CMD_STRAIGHT 100 m at 0.2 m/s (500 s of device time; between windows a move with less than
  300 s left is stopped and a new one started), so every window measures a moving robot; each
  window checks that the wheels still turn at its end. Real-time factor = device seconds /
  wall seconds.
- the same with the in-process ``messages`` transport (no encoding), for reference;
- the same with ``--firmware native`` (the C firmware of firmware/core through ctypes, wire
  transport), in the same run, interleaved with the model's windows;
- **served over a pty** at ``--speedup max`` with a ground-station Link attached (the emulator
  in a child process, as the ground station runs it), during the same move, from the device
  time the host sees;
- **a batch** of 8 robots in one process stepped round-robin, one period each: aggregate robot
  seconds per wall second.

A profile (cProfile, one window) says where the in-process time goes.
"""

from __future__ import annotations

import cProfile
import io
import pstats
import statistics
import time
from collections import defaultdict
from typing import Any

from benchmarks.report import Section
from benchmarks.serve import ServedEmulator
from benchmarks.timing import progress
from firmware_emulator.config import EmulatorConfig
from firmware_emulator.device import Device
from groundstation.link import Link, SerialTransport
from protocol import (
    PROTOCOL_MAJOR,
    PROTOCOL_MINOR,
    SCHEMA_HASH,
    CmdCalibrate,
    CmdStop,
    CmdStraight,
    FrameEncoder,
    Heartbeat,
    Hello,
    Message,
)

TARGET_RTF = 100.0
TARGET_RTF_NATIVE = 500.0
PERIOD_S = 0.01
MOVE_MM, MOVE_SPEED = 100_000, 200  # 500 s of device time per move
RESTART_BELOW_S = 300.0  # a window runs at most ~2 s x 130x: start afresh with less left


class Driver:
    """Drives one in-process Device like the serial runtime does, host side included."""

    def __init__(self, seed: int, transport: str = "wire", firmware: str = "model") -> None:
        self.dev = Device(EmulatorConfig(seed=seed, transport=transport, firmware=firmware))
        self.wire = transport == "wire"
        self.enc = FrameEncoder()
        self.periods = 0
        self._request = 1
        self.move_started_ms = 0
        self._send(Hello(PROTOCOL_MAJOR, PROTOCOL_MINOR, SCHEMA_HASH, "bench"))

    def _send(self, msg: Message) -> None:
        if self.wire:
            self.dev.receive(self.enc.encode(msg))
        else:
            self.dev.submit(msg)

    def step(self, periods: int) -> None:
        dev = self.dev
        for _ in range(periods):
            dev.advance()
            self.periods += 1
            if self.wire:
                dev.take_tx(dev.tx_pending)  # the UART sends it; the host is not measured
            else:
                dev.drain_messages()
            if self.periods % 10 == 0:  # the host's HEARTBEAT every 100 ms
                now = dev.time_ms
                self._send(Heartbeat(now & 0xFFFFFFFF, now & 0xFFFFFFFF, 0, 0))

    def start_move(self) -> None:
        self.step(5)
        self._send(CmdCalibrate(1, 1000))
        self.step(120)
        self._straight()

    def _straight(self) -> None:
        self._request += 1
        self._send(CmdStraight(self._request, MOVE_MM, MOVE_SPEED))
        self.step(50)  # past the speed ramp
        self.move_started_ms = self.dev.time_ms
        if not self.moving:
            raise RuntimeError("the benchmark move did not start")

    def keep_moving(self) -> None:
        """Between windows: a move that may end within the next window is stopped and a new
        one started, so every window measures a robot driving (not one at rest)."""
        left_s = MOVE_MM / MOVE_SPEED - (self.dev.time_ms - self.move_started_ms) / 1e3
        if left_s > RESTART_BELOW_S and self.moving:
            return
        self._request += 1
        self._send(CmdStop(self._request))
        self.step(100)
        while self.dev.truth.left_m_s > 0.001 or self.dev.truth.right_m_s > 0.001:
            self.step(10)
        self.step(20)
        self._straight()

    @property
    def moving(self) -> bool:
        t = self.dev.truth
        return t.left_m_s > 0.1 and t.right_m_s > 0.1


def _rtf_window(drivers: list[Driver], seconds: float) -> tuple[float, float, bool]:
    """Robot-seconds per wall second and per CPU second of this thread over one window, and
    whether every robot still moved at its end. (On a shared machine the CPU-time figure is
    what a core of one's own would give; the wall-clock one is the real-time factor.)"""
    for d in drivers:
        d.keep_moving()
    periods = 0
    t0, c0 = time.perf_counter(), time.thread_time()
    deadline = t0 + seconds
    while time.perf_counter() < deadline:
        for d in drivers:
            d.step(10)
        periods += 10 * len(drivers)
    dt, dc = time.perf_counter() - t0, time.thread_time() - c0
    return periods * PERIOD_S / dt, periods * PERIOD_S / max(dc, 1e-9), all(
        d.moving for d in drivers)


def _profile(driver: Driver, seconds: float) -> tuple[list[dict[str, Any]], dict[str, float]]:
    prof = cProfile.Profile()
    prof.enable()
    _rtf_window([driver], seconds)
    prof.disable()
    stats = pstats.Stats(prof, stream=io.StringIO())
    raw: Any = stats.stats  # type: ignore[attr-defined]
    total = sum(v[2] for v in raw.values()) or 1.0
    rows = []
    areas: dict[str, float] = defaultdict(float)
    for (path, line, func), (_cc, calls, tottime, cumtime, _callers) in raw.items():
        where = _area(path)
        areas[where] += tottime
        rows.append({"function": f"{_short(path)}:{line}({func})", "calls": calls,
                     "tottime_s": tottime, "cumtime_s": cumtime, "share": tottime / total})
    rows.sort(key=lambda r: -r["tottime_s"])
    return rows[:15], {k: v / total for k, v in sorted(areas.items(), key=lambda kv: -kv[1])}


def _short(path: str) -> str:
    for marker in ("firmware_emulator/", "protocol/", "benchmarks/", "numpy/"):
        i = path.find(marker)
        if i >= 0:
            return path[i:]
    return path


def _area(path: str) -> str:
    for marker, name in (("firmware_emulator/hardware/", "plant models (hardware/)"),
                         ("firmware_emulator/firmware/", "firmware (firmware/)"),
                         ("firmware_emulator/native.py", "native firmware (C, via ctypes)"),
                         ("firmware_emulator/", "device glue (device.py)"),
                         ("protocol/", "protocol codec"), ("benchmarks/", "benchmark driver"),
                         ("numpy", "numpy (Python side)")):
        if marker in path:
            return name
    return "C built-ins (numpy ufuncs, struct, ...)" if path == "~" else "other"


def _served(quick: bool) -> dict[str, Any]:
    window = 1.5 if quick else 4.0
    with ServedEmulator(115200, speedup="max") as emu:
        link = Link(SerialTransport(emu.path, 115200))
        link.open()
        try:
            link.calibrate(1.0).wait(30)
            link.straight(MOVE_MM / 1e3, MOVE_SPEED / 1e3)
            link.wait_for(lambda: link.stats.rx_by_type.get("MOVE_PROGRESS", 0) > 0, 10)
            time.sleep(0.3)  # past the ramp
            s0, d0, t0 = emu.ask("stats"), link.device_time_ms or 0, time.perf_counter()
            time.sleep(window)  # a measurement window: the emulator and the Link run meanwhile
            d1, t1, s1 = link.device_time_ms or 0, time.perf_counter(), emu.ask("stats")
            moving = link.store.latest.get("TELEMETRY")
            state = moving[1].state if moving else None
            link.stop().wait(10)
        finally:
            link.close()
    dev_s = ((d1 - d0) & 0xFFFFFFFF) / 1e3
    return {"rtf": dev_s / (t1 - t0), "device_s": dev_s, "wall_s": t1 - t0,
            "lockstep_stalls": s1["lockstep"]["stalls"] - s0["lockstep"]["stalls"],
            "server_rtf_since_start": s1["real_time_factor"], "state_at_end": state}


def run(quick: bool) -> Section:
    sec = Section("emulator", "Emulator: real-time factor of the 100 us lockstep")
    window = 0.7 if quick else 2.0
    rounds = 1 if quick else 5

    progress("emulator: one robot in-process")
    wire, msgs, native = Driver(1), Driver(1, "messages"), Driver(1, firmware="native")
    wire.start_move()
    msgs.start_move()
    native.start_move()
    wire_rtf, wire_cpu, msg_rtf, nat_rtf, nat_cpu, still = [], [], [], [], [], True
    for _ in range(rounds):  # interleaved, like every comparison here
        r, c, ok = _rtf_window([wire], window)
        wire_rtf.append(r)
        wire_cpu.append(c)
        still &= ok
        r, c, ok = _rtf_window([msgs], window)
        msg_rtf.append(r)
        still &= ok
        r, c, ok = _rtf_window([native], window)
        nat_rtf.append(r)
        nat_cpu.append(c)
        still &= ok
    rtf = statistics.median(wire_rtf)
    sec.add("realtime_factor", "one robot in-process (Device.advance, wire transport)", rtf,
            "x", f"device s / wall s, median of {rounds} windows of {window:g} s during "
            "CMD_STRAIGHT: " + ", ".join(f"{x:.1f}" for x in wire_rtf)
            + ("" if still else "; WARNING: a move had ended before a window did"),
            (">=", TARGET_RTF))
    sec.add("realtime_factor_cpu", "the same per CPU second of the emulating thread",
            statistics.median(wire_cpu), "x",
            "device s / thread CPU s: the wall-clock figure less the time other processes "
            "took the core (load average in the machine line)")
    sec.add("realtime_factor_messages", "one robot in-process, messages transport (no codec)",
            statistics.median(msg_rtf), "x",
            "Device(transport='messages'): the same firmware and plant without encoding")

    sec.add("realtime_factor_native", "one robot in-process, --firmware native (the C "
            "firmware)", statistics.median(nat_rtf), "x",
            "Device(firmware='native'), wire transport, the same move, windows interleaved "
            "with the model's: " + ", ".join(f"{x:.1f}" for x in nat_rtf)
            + f"; per CPU second {statistics.median(nat_cpu):.1f}x; "
            f"{statistics.median(nat_rtf) / max(rtf, 1e-9):.2f}x the model's figure",
            (">=", TARGET_RTF_NATIVE))

    progress("emulator: profile")
    rows, areas = _profile(wire, 0.5 if quick else 1.5)
    nat_rows, nat_areas = _profile(native, 0.5 if quick else 1.5)

    progress("emulator: served over a pty, speed-up max")
    served = _served(quick)
    sec.add("realtime_factor_pty_max", "one robot served on a pty, --speedup max, Link attached",
            served["rtf"], "x",
            f"device time seen by the host over {served['wall_s']:.1f} s during CMD_STRAIGHT "
            f"(emulator in a child process, Link at 115200 baud); "
            f"{served['lockstep_stalls']} lockstep stalls (each 50 ms of device time waits for "
            "the host's HEARTBEAT echo)")

    progress("emulator: batch of 8")
    batch = [Driver(10 + i) for i in range(8)]
    for d in batch:
        d.start_move()
    batch_rates, batch_cpu = [], []
    for _ in range(rounds):
        r, c, ok = _rtf_window(batch, window * 2)
        batch_rates.append(r)
        batch_cpu.append(c)
        still &= ok
    sec.add("batch8_robot_seconds_per_s", "8 robots in one process, round-robin",
            statistics.median(batch_rates), "x",
            f"aggregate robot-seconds per wall second (one core); "
            f"{statistics.median(batch_rates) / 8:.1f}x per robot; per CPU second "
            f"{statistics.median(batch_cpu):.1f}x")

    sec.details = {"wire_rtf": wire_rtf, "wire_rtf_cpu": wire_cpu, "messages_rtf": msg_rtf,
                   "native_rtf": nat_rtf, "native_rtf_cpu": nat_cpu,
                   "native_profile_top": nat_rows, "native_profile_areas": nat_areas,
                   "batch_rates": batch_rates, "batch_rates_cpu": batch_cpu,
                   "served": served, "profile_top": rows, "profile_areas": areas,
                   "moves_running_throughout": still}
    table = ["| where (tottime share) | share |", "|---|---|"]
    table += [f"| {k} | {100 * v:.0f} % |" for k, v in areas.items() if v >= 0.01]
    top = ["| function | calls | own time share |", "|---|---|---|"]
    top += [f"| `{r['function']}` | {r['calls']} | {100 * r['share']:.1f} % |"
            for r in rows[:10]]
    sec.notes.append("Where the in-process time goes (cProfile over one window; the profiler "
                     "itself slows everything about 2x, shares are what counts):\n\n"
                     + "\n".join(table) + "\n\n" + "\n".join(top))
    nat_table = ["| where (tottime share) | share |", "|---|---|"]
    nat_table += [f"| {k} | {100 * v:.0f} % |" for k, v in nat_areas.items() if v >= 0.01]
    sec.notes.append("With --firmware native the firmware is C and the plant models (numpy, "
                     "one block of 100 ticks per period) are most of what is left:\n\n"
                     + "\n".join(nat_table))
    return sec
