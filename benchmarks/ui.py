"""UI: CPU per second of 100 Hz telemetry with the plots on screen, and keystroke latency.

The real thing, headless: ``GroundStationApp`` over ``LinkBackend`` with the embedded emulator
(a child process on a pty, real time, TELEMETRY at 100 Hz and SIM_TRUTH at 50 Hz) in
``App.run_test(size=(160, 48))``. The robot is calibrated and driving a 20 m straight from the
dashboard's form, so every plot changes. Then:

- **CPU**: CPU seconds this process used per wall second over a window, from the kernel's
  per-thread counters (``/proc/self/task``), split into the UI's event loop (the main thread)
  and the link layer's threads (reader, service). The emulator, a separate process, is not
  counted.
- **keystroke to screen**: a key is posted as the terminal driver posts it; the latency ends
  when the first frame composed once the app's state shows the key's effect has been turned
  into terminal output (see :class:`ScreenWrites`), i.e. the first frame that reflects it.
  Two kinds: switching screens (F5 events, F2 back to the dashboard: a full redraw) and
  typing into a form field.
  Keys are spaced by random pauses so they fall at every phase of the UI's timers.
"""

from __future__ import annotations

import asyncio
import os
import random
import statistics
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarks.report import Section
from benchmarks.timing import percentile, progress

TARGET_LATENCY_MS = 100.0
TARGET_TERMINAL_CPU = 0.10  # issue 17: in a real terminal at 160x48
MIN_SAMPLES = 300
TERMINAL_SIZES = ((160, 48), (80, 24), (240, 70))
TARGET_CPU = 0.15  # BRIEF §5: 15 % of one core at 100 Hz telemetry
SIZE = (160, 48)


def _thread_cpu() -> dict[int, float]:
    """CPU seconds (user + system) of every thread of this process, by native thread id."""
    tick = os.sysconf("SC_CLK_TCK")
    out: dict[int, float] = {}
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/stat", encoding="ascii") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue  # the thread ended meanwhile
        out[int(tid)] = (int(fields[11]) + int(fields[12])) / tick
    return out


def _key_event(key: str) -> Any:
    from textual import events
    from textual.keys import key_to_character

    return events.Key(key, key_to_character(key))


class ScreenWrites:
    """Hooks the app's ``_display``: what a terminal would be sent, when, and pending probes.

    Headless Textual composes every frame but skips turning it into the terminal's escape
    sequences (``App._display`` returns early), so the hook does that part itself, exactly as
    ``_display`` would for a real terminal: its CPU time is then counted like a live UI's, and
    the moment the sequence is ready is when a terminal would get the frame.
    """

    def __init__(self, app: Any) -> None:
        from textual._compositor import CompositorUpdate

        self.count = 0
        self.bytes = 0
        self._probe: tuple[Callable[[], bool], list[float]] | None = None
        original = app._display

        def display(screen: Any, renderable: Any) -> None:
            original(screen, renderable)
            if renderable is None or app._batch_count:
                return
            console = app.console
            if isinstance(renderable, CompositorUpdate):
                sequence = renderable.render_segments(console)
            else:
                sequence = console._render_buffer(console.render(renderable))
            self.count += 1
            self.bytes += len(sequence)
            probe = self._probe
            if probe is not None and probe[0]():
                probe[1].append(time.perf_counter())
                self._probe = None

        app._display = display

    async def latency(self, app: Any, key: str, reflected: Callable[[], bool],
                      timeout: float = 5.0) -> float | None:
        """ms from posting ``key`` to the first frame sent once ``reflected()`` holds."""
        hit: list[float] = []
        self._probe = (reflected, hit)
        t0 = time.perf_counter()
        app.post_message(_key_event(key))
        deadline = t0 + timeout
        while not hit and time.perf_counter() < deadline:
            await asyncio.sleep(0.002)
        self._probe = None
        return (hit[0] - t0) * 1e3 if hit else None


async def _wait(predicate: Callable[[], object], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout:g} s waiting for {what}")
        await asyncio.sleep(0.02)


async def _press(app: Any, *keys: str) -> None:
    for key in keys:
        app.post_message(_key_event(key))
        await asyncio.sleep(0.01)


async def _cpu_window(app: Any, plots: list[Any], writes: ScreenWrites,
                      window: float) -> dict[str, Any]:
    """CPU per wall second of this process's threads over one window, split by role."""
    names = {t.native_id: t.name for t in threading.enumerate()}
    main_id = threading.main_thread().native_id
    renders0 = sum(p.renders for p in plots)
    writes0, bytes0 = writes.count, writes.bytes
    c0, t0 = _thread_cpu(), time.perf_counter()
    await asyncio.sleep(window)  # the app, its timers and the link run meanwhile
    c1, t1 = _thread_cpu(), time.perf_counter()
    dt = t1 - t0
    per_thread = {tid: c1[tid] - c0.get(tid, 0.0) for tid in c1}
    total = sum(per_thread.values()) / dt
    main = per_thread.get(main_id, 0.0) / dt
    names.update({t.native_id: t.name for t in threading.enumerate()})
    link = sum(v for tid, v in per_thread.items() if names.get(tid, "").startswith("gs-")) / dt
    return {"total": total, "ui_main_thread": main, "link_threads": link,
            "other_threads": max(0.0, total - main - link), "window_s": dt,
            "plot_renders_per_s": (sum(p.renders for p in plots) - renders0) / dt,
            "screen_writes_per_s": (writes.count - writes0) / dt,
            "terminal_bytes_per_s": (writes.bytes - bytes0) / dt, "plots": len(plots),
            "by_thread": {names.get(tid, str(tid)): v / dt for tid, v in per_thread.items()
                          if v}}


async def _session(quick: bool, log_dir: Path) -> dict[str, Any]:
    from groundstation.ui.app import GroundStationApp
    from groundstation.ui.link_backend import LinkBackend
    from groundstation.ui.screens.dashboard import DashboardScreen
    from groundstation.ui.screens.log import LogScreen
    from groundstation.ui.widgets.braille_plot import BraillePlot
    from groundstation.ui.widgets.command_panel import FieldInput
    from protocol import MoveState, StatusFlags

    window = 2.0 if quick else 4.0
    windows = 1 if quick else 3
    samples = 5 if quick else 300  # per figure (switch: F5 and F2 count one each)
    rng = random.Random(4)
    backend = LinkBackend(None, speedup=1, seed=5)
    app = GroundStationApp(backend, log_dir=log_dir)
    out: dict[str, Any] = {}
    try:
        async with app.run_test(size=SIZE):
            writes = ScreenWrites(app)
            await _wait(lambda: app.connected and app.params, 30, "handshake and PARAM_LIST")
            progress("ui: calibrating, then driving")
            await _press(app, "c")
            await _wait(lambda: app.snapshot.flags & StatusFlags.CALIBRATED, 30, "calibrated")
            await _wait(lambda: app.snapshot.state == MoveState.IDLE, 30, "calibration end")
            await _press(app, "tab", *"20", "tab", *"0.3", "enter", "escape")
            await _wait(lambda: app.snapshot.state == MoveState.STRAIGHT, 30, "moving")
            await asyncio.sleep(1.0)  # plots filled, past the ramp
            if not isinstance(app.screen, DashboardScreen):
                raise RuntimeError("the dashboard is not on screen")
            plots = list(app.screen.query(BraillePlot))

            progress(f"ui: CPU, {windows} windows of {window:g} s")
            cpus = [await _cpu_window(app, plots, writes, window) for _ in range(windows)]
            out["cpu_windows"] = cpus
            out["cpu"] = min(cpus, key=lambda c: abs(c["total"] - statistics.median(
                x["total"] for x in cpus)))  # the median window
            moving = app.snapshot.state == MoveState.STRAIGHT

            progress("ui: keystroke latency")
            switch: list[float] = []
            missed = 0
            for _ in range(max(1, samples // 2)):
                for key, screen in (("f5", LogScreen), ("f2", DashboardScreen)):
                    await asyncio.sleep(rng.uniform(0.02, 0.08))
                    ms = await writes.latency(app, key,
                                              lambda s=screen: isinstance(app.screen, s))
                    if ms is None:
                        missed += 1
                    else:
                        switch.append(ms)
            await _wait(lambda: isinstance(app.screen, DashboardScreen), 5, "dashboard")
            await _press(app, "tab")
            await _wait(lambda: isinstance(app.focused, FieldInput), 5, "a focused field")
            field = app.focused
            await _press(app, "end")
            typing: list[float] = []
            for i in range(samples):
                await asyncio.sleep(rng.uniform(0.02, 0.08))
                before = field.value
                key = "backspace" if i % 2 else "7"
                ms = await writes.latency(app, key, lambda b=before: field.value != b)
                if ms is None:
                    missed += 1
                else:
                    typing.append(ms)
            await _press(app, "escape", "s")  # leave the field, stop the robot
            out["latency"] = {"switch_ms": switch, "typing_ms": typing, "missed": missed}
            out["moving_during_cpu_window"] = moving
            await app.shutdown_link()
    finally:
        backend.close()
    return out


def _terminal_figures(sec: Section, quick: bool) -> None:
    """The UI process in a pty of each size: idle on the dashboard, then driving a straight."""
    from benchmarks.ui_terminal import session

    if quick:  # (the suite's smoke run: a UI process of its own would not fit its time)
        sec.notes.append("Real-terminal figures are not measured in quick mode.")
        return
    try:
        import pyte  # noqa: F401  (the bench extra: `make bench` installs it)
    except ImportError:
        sec.notes.append("Real-terminal figures not measured: pyte is not installed "
                         "(`make bench` installs the bench extra).")
        return
    windows, window_s = 3, 4.0
    runs = {}
    for cols, rows in TERMINAL_SIZES:
        tag = f"{cols}x{rows}"
        runs[tag] = r = session(cols, rows, windows, window_s, drive=True)
        target = ("<", TARGET_TERMINAL_CPU) if (cols, rows) == (160, 48) else None
        for state, key, what in (("moving", "terminal_cpu_s_per_s", "driving a straight"),
                                 ("idle", "terminal_idle_cpu_s_per_s", "idle on the dashboard")):
            ws = r.get(state)
            label = f"CPU s per s in a real terminal at {tag}, {what}"
            if not ws:
                sec.add(f"{key}_{tag}", label, None, "CPU s/s",
                        r.get(f"{state}_error", "not measured"), target)
                continue
            values = [w["cpu_s_per_s"] for w in ws]
            med = statistics.median(values)
            sec.add(f"{key}_{tag}", label, med, "CPU s/s",
                    f"the UI process (all threads) on a pty read as fast as it writes; median of "
                    f"{len(values)} windows of {window_s:g} s ("
                    + ", ".join(f"{v:.3f}" for v in values) + "); "
                    f"{statistics.median(w['terminal_bytes_per_s'] for w in ws) / 1e3:.0f} kB/s "
                    "written to the terminal", target)
    sec.details["terminal"] = runs
    sec.notes.append(
        "Real terminal: `groundstation` (the UI and its embedded emulator, as `make demo` runs "
        "it) on the slave side of a pty of each size, TERM=xterm-256color; the benchmark is "
        "the terminal, reading everything as it comes (a VT emulator, pyte, reads the screen "
        "while the harness waits for a state, not inside the windows). CPU is the UI "
        "process's utime + stime from /proc (the emulator is its own process). The headless "
        "figures above it are `App.run_test` in this process. This machine is shared with "
        "other jobs (see the load average): absolute CPU figures move by tens of percent "
        "between runs, so compare sizes and states within one run.")


def run(quick: bool) -> Section:
    sec = Section("ui", "UI: in a real terminal (pty) and headless, with live 100 Hz telemetry")
    with tempfile.TemporaryDirectory(prefix="bench-ui-") as tmp:
        data = asyncio.run(_session(quick, Path(tmp)))
    _terminal_figures(sec, quick)
    cpu, lat = data["cpu"], data["latency"]
    sec.add("cpu_s_per_s", "CPU s per s, whole ground-station process (plots on screen)",
            cpu["total"], "CPU s/s",
            f"median of {len(data['cpu_windows'])} windows of {cpu['window_s']:.1f} s ("
            + ", ".join(f"{c['total']:.3f}" for c in data["cpu_windows"])
            + ") of a live straight: UI event loop "
            f"{cpu['ui_main_thread']:.3f}, link threads {cpu['link_threads']:.3f}, other "
            f"{cpu['other_threads']:.3f}; {cpu['plots']} plots redrawn "
            f"{cpu['plot_renders_per_s']:.0f} times/s in all, {cpu['screen_writes_per_s']:.0f} "
            "screen writes/s" + ("" if data["moving_during_cpu_window"] else
                                 "; WARNING: the robot was not moving at the end"),
            ("<", TARGET_CPU))
    sec.add("cpu_ui_thread_s_per_s", "CPU s per s, the UI's event loop alone",
            cpu["ui_main_thread"], "CPU s/s", "the main thread (Textual's loop and timers)")
    for kind, key, label in (("switch", "switch_ms", "switch screens (F5/F2)"),
                             ("typing", "typing_ms", "type into a form field")):
        values = lat[key]
        if not values:
            sec.add(f"key_{kind}_p50_ms", f"keystroke to screen, {label}: p50", None, "ms")
            continue
        sec.add(f"key_{kind}_p50_ms", f"keystroke to screen, {label}: p50",
                percentile(values, 50), "ms",
                f"{len(values)} keys; mean {statistics.fmean(values):.1f} ms",
                ("<", TARGET_LATENCY_MS))
        sec.add(f"key_{kind}_p99_ms", f"keystroke to screen, {label}: p99",
                percentile(values, 99), "ms", f"{len(values)} keys", ("<", TARGET_LATENCY_MS))
        sec.add(f"key_{kind}_max_ms", f"keystroke to screen, {label}: max", max(values), "ms",
                f"the worst of {len(values)} keys")
        sec.add(f"key_{kind}_samples", f"keystroke to screen, {label}: samples", len(values),
                "count", "keys measured (issue 17: at least 300, so p99 is not the worst one)",
                (">=", MIN_SAMPLES))
    if lat["missed"]:
        sec.notes.append(f"{lat['missed']} keys never showed on screen within 5 s.")
    sec.details = data
    sec.notes.append(
        "Latency ends when the first frame composed after the app's state reflects the key is "
        "ready for the terminal (`App._display` hooked; headless Textual skips making the "
        "terminal's escape sequences, so the hook makes them, and their CPU is counted); the "
        "terminal emulator's own drawing is not included. CPU is per thread from "
        "/proc/self/task; the emulator runs in its own process and is not counted. The CPU "
        "target is the brief's goal (15 % of one core at 100 Hz telemetry), applied to the "
        "whole process.")
    return sec
