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
- the same with ``--firmware arm`` (the C firmware's ARM image instruction by instruction on
  the emulated LPC2294), in the same run, and served over a pty with a Link attached, and a
  profile of where its time goes (unicorn executing, the MMIO callbacks, the plant);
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
from groundstation.link.handshake import hello
from groundstation.link.session import HostSession
from protocol import (
    CmdCalibrate,
    CmdStop,
    CmdStraight,
    Heartbeat,
    Message,
    u32,
    u32_diff,
)

TARGET_RTF = 100.0
TARGET_RTF_NATIVE = 500.0
TARGET_RTF_ARM = 1.0
TARGET_PTY_RATIO = 0.8  # issue 17 item 6: on a pty within 80 % of in-process
PERIOD_S = 0.01
MOVE_MM, MOVE_SPEED = 100_000, 200  # 500 s of device time per move
RESTART_BELOW_S = 300.0  # a window runs at most ~2 s x 130x: start afresh with less left


class Driver:
    """Drives one in-process Device like the serial runtime does, host side included."""

    def __init__(self, seed: int, transport: str = "wire", firmware: str = "model") -> None:
        if firmware == "arm":
            from firmware_emulator.arm import ArmDevice

            self.dev: Any = ArmDevice(EmulatorConfig(seed=seed))
        else:
            self.dev = Device(EmulatorConfig(seed=seed, transport=transport,
                                             firmware=firmware))
        self.wire = transport == "wire"
        # the ground station's session numbers and encodes what the host sends; what the
        # device sends is thrown away undecoded (the host is not measured)
        self.session = HostSession(port="bench")
        self.periods = 0
        self.move_started_ms = 0
        self._send(hello("bench"))

    def _send(self, msg: Message) -> None:
        session = self.session
        session.send(msg)
        if self.wire:
            self.dev.receive(session.data_to_send())
        else:
            for out in session.frames_to_send():
                self.dev.submit(out.msg)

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
                now = u32(dev.time_ms)
                self._send(Heartbeat(now, now, 0, 0))

    def start_move(self, calibrate_ms: int = 1000) -> None:
        self.step(5)
        self._send(CmdCalibrate(self.session.request_id(), calibrate_ms))
        self.step(calibrate_ms // 10 + 20)
        self._straight()

    def _straight(self) -> None:
        self._send(CmdStraight(self.session.request_id(), MOVE_MM, MOVE_SPEED))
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
        self._send(CmdStop(self.session.request_id()))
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
    raw: Any = stats.stats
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
                         ("unicorn", "unicorn (ARM instructions, its Python binding)"),
                         ("firmware_emulator/arm/bus.py", "arm: MMIO callbacks (bus.py)"),
                         ("firmware_emulator/arm/device.py", "arm: scheduler (device.py)"),
                         ("firmware_emulator/arm/cpu.py", "arm: core glue (cpu.py)"),
                         ("firmware_emulator/arm/", "arm: peripheral models"),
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
    dev_s = u32_diff(d1, d0) / 1e3
    periods = max(1, s1["periods"] - s0["periods"])
    return {"rtf": dev_s / (t1 - t0), "device_s": dev_s, "wall_s": t1 - t0,
            "lockstep_stalls": s1["lockstep"]["stalls"] - s0["lockstep"]["stalls"],
            # wall time the emulator's clock waited, by reason (the rest it ran periods)
            "blocked_share": {k: (v - s0["blocked_s"][k]) / (t1 - t0)
                              for k, v in s1["blocked_s"].items()},
            "port_writes_per_period": (s1["host_buffer"]["writes"]
                                       - s0["host_buffer"]["writes"]) / periods,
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
    # in-process windows right before and after: the pty figure's peer in the same minute
    around = [_rtf_window([wire], window)[0]]
    served = _served(quick)
    around.append(_rtf_window([wire], window)[0])
    stall_rate = served["lockstep_stalls"] / served["device_s"] if served["device_s"] else 0.0
    sec.add("realtime_factor_pty_max", "one robot served on a pty, --speedup max, Link attached",
            served["rtf"], "x",
            f"device time seen by the host over {served['wall_s']:.1f} s during CMD_STRAIGHT "
            f"(emulator in a child process, Link at 115200 baud); "
            f"{served['lockstep_stalls']} lockstep stalls, {stall_rate:.1f} per device second, "
            f"{100 * served['blocked_share']['lockstep']:.0f} % of the wall time waiting for "
            f"the host's echo (see below); {served['port_writes_per_period']:.2f} port writes "
            "per servo period")
    peer = statistics.median(around)
    sec.add("pty_vs_inprocess_ratio", "served on a pty / in-process, same minute",
            served["rtf"] / peer if peer > 0 else None, "x",
            "realtime_factor_pty_max over the in-process figure measured just before and "
            "after it (" + ", ".join(f"{x:.1f}x" for x in around) + ")",
            (">=", TARGET_PTY_RATIO))
    sec.notes.append(
        "Lockstep stalls (SPEC §7): the device may run at most 100 ms of device time past the "
        "latest HEARTBEAT echo it has parsed, and the host echoes every 50 ms of device time "
        "it has seen. An echo reaches the firmware after the TELEMETRY that carried the time "
        "crossed the 115200 line (its queue and wire time, 5-8 ms of device time), the host's "
        "reaction (pty wake-up, decode, the heartbeat written back), the HEARTBEAT's own wire "
        "time (1.3 ms) and the period boundary at which it is parsed. Only the host's "
        "reaction is wall time, and at about 100x real time each wall millisecond of it is "
        "100 ms of device time: a stall happens whenever one echo round trip takes more than "
        "about (100 - 50 - 15) ms / speed-up, 0.3 ms of wall time at 100x. So the stalls "
        "measure the host's and the emulator's thread wake-ups on this machine, not a "
        "protocol cost; fewer need a host that echoes sooner (a shorter step) or is woken "
        "sooner, not a faster emulator. Since issue 17 host bytes are parsed one servo "
        "period sooner (runtime/engine.py), which gives each echo 10 ms more slack. The "
        "figure above gives the share of the window the emulator's clock spent waiting for "
        "the echo (`blocked_s` in the server's stats); the rest it ran periods. What the "
        "served loop spends beyond the in-process one is its port: a pty read each period "
        "that found nothing cost it 4-20 % more CPU per period (side by side in one process, "
        "the more the busier the machine: the tty layer's work, not the system call), so the "
        "port is read only when epoll says input is there; a write each period cost about "
        "5-10 % more, so unpaced it writes only what the host acts on: the period in which "
        "the device time passes the latest echo by 50 ms (the host's next HEARTBEAT; and the "
        "next period if a frame was cut), before every wait, else at most 4 ms of wall time "
        "apart.")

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
                   "served": served, "inprocess_around_served": around,
                   "profile_top": rows, "profile_areas": areas,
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
    progress("emulator: --firmware arm in-process and served")
    arm_section(sec, quick, rtf, statistics.median(nat_rtf), statistics.median(wire_cpu))
    return sec


def _served_arm(window: float) -> dict[str, Any]:
    """firmware-emulator --firmware arm --speedup max in a child process, a Link attached."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    proc = subprocess.Popen([sys.executable, "-m", "firmware_emulator", "--firmware", "arm",
                             "--speedup", "max", "-q"], stdout=subprocess.PIPE, text=True,
                            cwd=root)
    try:
        assert proc.stdout is not None
        path = proc.stdout.readline().strip()
        # the chip runs below real time: the link's wall-clock patience, stretched
        link = Link(SerialTransport(path, 115200), lost_after_s=20.0, handshake_interval_s=3.0,
                    command_options={"retry_interval": 5.0, "probe_after": 10.0,
                                     "lost_after": 60.0})
        link.open()
        try:
            link.calibrate(0.5).wait(120)
            link.straight(MOVE_MM / 1e3, MOVE_SPEED / 1e3)
            link.wait_for(lambda: link.stats.rx_by_type.get("MOVE_PROGRESS", 0) > 0, 60)
            d0, t0 = link.device_time_ms or 0, time.perf_counter()
            c0 = _child_cpu(proc.pid)
            time.sleep(window)  # a measurement window: the emulator and the Link run meanwhile
            d1, t1 = link.device_time_ms or 0, time.perf_counter()
            c1 = _child_cpu(proc.pid)
            link.stop().wait(30)
        finally:
            link.close()
    finally:
        proc.terminate()
        proc.wait(10)
    dev_s = u32_diff(d1, d0) / 1e3
    return {"rtf": dev_s / (t1 - t0), "device_s": dev_s, "wall_s": t1 - t0,
            "rtf_cpu": dev_s / max(c1 - c0, 1e-9)}


def _child_cpu(pid: int) -> float:
    import os

    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


def arm_section(sec: Section, quick: bool, model_rtf: float, native_rtf: float,
                model_cpu: float = float("nan")) -> None:
    """emulator.realtime_factor_arm (in-process) and _served (ground station attached)."""
    from firmware_emulator.arm import DEFAULT_ELF

    if not DEFAULT_ELF.exists():
        sec.notes.append("--firmware arm: not measured, no image (make firmware builds it)")
        return
    window = 1.0 if quick else 3.0
    arm = Driver(1, firmware="arm")
    arm.start_move(calibrate_ms=500)  # the chip runs below real time: a shorter start
    s0 = arm.dev.stats()
    p0 = arm.periods
    rates, cpus = [], []
    for _ in range(1 if quick else 3):
        r, c, _ok = _rtf_window([arm], window)
        rates.append(r)
        cpus.append(c)
    s1 = arm.dev.stats()
    ticks = (arm.periods - p0) * 100
    mmio = (s1["mmio_total"] - s0["mmio_total"])
    sec.add("realtime_factor_arm", "one robot in-process, --firmware arm (the ARM image on the "
            "emulated LPC2294)", statistics.median(rates), "x",
            "ArmDevice, the same move, in the same run as the model's and native's windows: "
            + ", ".join(f"{x:.2f}" for x in rates)
            + f"; per CPU second {statistics.median(cpus):.2f}x; "
            f"{statistics.median(rates) / max(native_rtf, 1e-9):.4f}x native's figure, "
            f"{statistics.median(rates) / max(model_rtf, 1e-9):.3f}x the model's; per CPU "
            f"second {statistics.median(cpus) / max(model_cpu, 1e-9):.4f}x the model's (times "
            "the model's unloaded figure gives what an idle core would do)",
            (">=", TARGET_RTF_ARM))
    rows, areas = _profile(arm, 0.5 if quick else 1.5)
    try:
        served = _served_arm(2.0 if quick else 5.0)
    except Exception as exc:  # noqa: BLE001 - reported, not hidden, and the rest stays
        sec.notes.append(f"--firmware arm served: not measured ({type(exc).__name__}: {exc})")
        served = {"rtf": float("nan"), "wall_s": 0.0, "rtf_cpu": float("nan")}
    sec.add("realtime_factor_arm_served", "--firmware arm served on a pty, --speedup max, "
            "Link attached", served["rtf"], "x",
            f"device time seen by the host over {served['wall_s']:.1f} s during CMD_STRAIGHT; "
            f"per CPU second of the emulator process {served['rtf_cpu']:.2f}x",
            (">=", TARGET_RTF_ARM))
    per_tick = mmio / max(1, ticks) if ticks else 0.0
    table = ["| where (tottime share) | share |", "|---|---|"]
    table += [f"| {k} | {100 * v:.0f} % |" for k, v in areas.items() if v >= 0.01]
    sec.notes.append(
        "With --firmware arm the time goes to unicorn (each emu_start slice, one or two per "
        "100 us tick, and the instructions) and to the Python MMIO callbacks "
        f"({per_tick:.1f} per tick here; a callback costs about 2 us on an idle machine): "
        "\n\n" + "\n".join(table))
    sec.details["arm_rtf"] = rates
    sec.details["arm_rtf_cpu"] = cpus
    sec.details["arm_profile_top"] = rows
    sec.details["arm_profile_areas"] = areas
    sec.details["arm_served"] = served
    sec.details["arm_stats"] = {k: s1[k] for k in ("mmio_callbacks", "slices", "rewinds",
                                                   "late_commands")}
