"""Link: the ground station's Link against the emulator on a pty, in real time (speed-up 1).

The emulator runs in a child process (:mod:`benchmarks.serve`) at the emulated baud rate; the
host is :class:`groundstation.link.Link` over pyserial, as in production. For each baud rate:

- **throughput**: bytes the host received over a window of a few seconds against the line's
  capacity, baud / 10 bytes per second (8N1), first at the firmware's own load (TELEMETRY at
  100 Hz, SIM_TRUTH at 50 Hz, heartbeats, status), then with the device's TX queue kept full
  (``FillingDevice``: extra TELEMETRY through the firmware's own TX path, so the line never
  idles). Zero loss is checked, not assumed: no sequence gaps or bad frames at the host, no TX
  overflow in the firmware, nothing dropped by the emulator's host buffer;
- **command round trip**: PARAM_GET through ``Link.param_get`` one after another at the
  firmware's own load, against the wire time of the bytes involved (request + PARAM_VALUE +
  ACK, 10 bits per byte). The device answers at its next servo period (every 10 ms), so about
  5 ms on average above the wire time is the design's floor; the target is the wire time plus
  two servo periods plus 5 ms at p99.
"""

from __future__ import annotations

import random
import statistics
import time
from typing import Any

from benchmarks.report import Section
from benchmarks.serve import ServedEmulator
from benchmarks.timing import percentile, progress
from groundstation.link import Link, SerialTransport
from protocol import ParamGet, encode_frame

BAUDS = (115200, 921600)
SERVO_PERIOD_MS = 10.0
RTT_SLACK_MS = 5.0  # issue 17: p99 within the wire time + two servo periods + 5 ms
TARGET_FRACTION = 0.9


def _rx(link: Link) -> dict[str, int]:
    rx = link.stats.rx
    return {"bytes": rx.bytes, "frames": rx.frames, "gaps": rx.seq_gaps, "errors": rx.errors,
            "telemetry": link.stats.rx_by_type.get("TELEMETRY", 0)}


def _window(link: Link, emu: ServedEmulator, seconds: float) -> dict[str, Any]:
    """Counters over one window of ``seconds``: host side and emulator side."""
    e0 = emu.ask("stats")
    r0, t0 = _rx(link), time.perf_counter()
    time.sleep(seconds)  # a measurement window, not synchronisation: the threads run meanwhile
    r1, t1 = _rx(link), time.perf_counter()
    e1 = emu.ask("stats")
    dt = t1 - t0
    d = {k: r1[k] - r0[k] for k in r0}
    fw0, fw1 = e0["firmware"], e1["firmware"]
    hb0, hb1 = e0["host_buffer"], e1["host_buffer"]
    return {
        "seconds": dt,
        "bytes_per_s": d["bytes"] / dt,
        "fraction": d["bytes"] / dt / (emu.baud / 10),
        "frames": d["frames"], "telemetry_frames": d["telemetry"],
        "seq_gaps": d["gaps"], "rx_errors": d["errors"],
        "tx_overflows": fw1["tx_overflows"] - fw0["tx_overflows"],
        "host_buffer_dropped": (hb1["dropped_full"] - hb0["dropped_full"]
                                + hb1["dropped_no_host"] - hb0["dropped_no_host"]),
        "filler_frames": fw1["filler_frames"] - fw0["filler_frames"],
        "device_s": (e1["device_time_ms"] - e0["device_time_ms"]) / 1e3,
        "clock_rebases": e1["lockstep"]["clock_rebases"] - e0["lockstep"]["clock_rebases"],
    }


def _lossless(w: dict[str, Any]) -> bool:
    return not (w["seq_gaps"] or w["rx_errors"] or w["tx_overflows"] or w["host_buffer_dropped"])


def _round_trips(link: Link, n: int) -> dict[str, Any]:
    """PARAM_GETs one after another, each after a random 0-10 ms pause so that requests fall
    at every phase of the device's 10 ms servo period (back to back, they would all land at
    the same phase and measure one point of it)."""
    rng = random.Random(3)
    rtts: list[float] = []
    walls: list[float] = []
    retried = 0
    sizes = None
    for _ in range(n):
        time.sleep(rng.uniform(0.0, 0.010))
        t0 = time.perf_counter()
        result = link.param_get("kp").wait(5)
        walls.append((time.perf_counter() - t0) * 1e3)
        if result.rtt_ms is None:
            retried += 1
            continue
        rtts.append(result.rtt_ms)
        if sizes is None:
            request = encode_frame(ParamGet(result.request_id, result.param_values[0].param_id))
            sizes = (len(request), len(encode_frame(result.param_values[0])),
                     len(encode_frame(result.ack)))
    return {"rtt_ms": rtts, "wall_ms": walls, "retransmitted": retried, "sizes": sizes}


def _loss_text(w: dict[str, Any]) -> str:
    return (f"{w['seq_gaps']} frames missing by sequence, {w['rx_errors']} bad frames, "
            f"{w['tx_overflows']} firmware TX overflows, {w['host_buffer_dropped']} bytes "
            "dropped by the emulator's host buffer (0.25 s of line time)")


def _one_baud(baud: int, quick: bool, sec: Section) -> dict[str, Any]:
    window = 1.5 if quick else 3.0
    windows = 1 if quick else 3
    trips = 30 if quick else 200
    tag = "115k2" if baud == 115200 else f"{baud // 1000}k"
    with ServedEmulator(baud, fill=True, tx_buffer=4096) as emu:
        link = Link(SerialTransport(emu.path, baud))
        link.open()
        try:
            time.sleep(0.5)  # settle: the handshake's own traffic is not part of a window
            progress(f"link {baud}: firmware's own load")
            natural = _window(link, emu, window)
            progress(f"link {baud}: round trips")
            rt = _round_trips(link, trips)
            progress(f"link {baud}: saturated")
            emu.ask("fill on")
            time.sleep(0.5)
            saturated = [_window(link, emu, window) for _ in range(windows)]
            emu.ask("fill off")
        finally:
            link.close()
    byte_time_ms = 10 / baud * 1e3
    wire_ms = sum(rt["sizes"] or (0,)) * byte_time_ms
    p50, p99 = percentile(rt["rtt_ms"], 50), percentile(rt["rtt_ms"], 99)
    fraction = statistics.median(w["fraction"] for w in saturated)
    total = {k: sum(w[k] for w in saturated)
             for k in ("seq_gaps", "rx_errors", "tx_overflows", "host_buffer_dropped",
                       "telemetry_frames", "frames")}
    lossy = [w for w in saturated if not _lossless(w)]
    seconds = sum(w["seconds"] for w in saturated)
    sec.add(f"saturated_fraction_{tag}",
            f"{baud} baud: line utilisation with zero loss, TX queue kept full", fraction,
            "fraction",
            f"median of {windows} windows of {window:g} s: "
            + ", ".join(f"{w['fraction']:.3f}" for w in saturated)
            + f" of {baud // 10:,} B/s; {total['telemetry_frames']} TELEMETRY frames; "
            + ("zero loss" if not lossy else f"loss in {len(lossy)} of {windows} windows: "
               + _loss_text(total)),
            (">=", TARGET_FRACTION),
            failed_condition="" if not lossy else (
                f"not lossless: {total['seq_gaps']} of "
                f"{total['frames'] + total['seq_gaps']} frames lost "
                f"(utilisation {fraction:.3f})"))
    sec.add(f"saturated_lost_frames_{tag}", f"{baud} baud: frames lost while saturated",
            total["seq_gaps"], "count",
            f"over {seconds:.1f} s; {_loss_text(total)}", ("<", 1))
    sec.add(f"natural_fraction_{tag}", f"{baud} baud: line utilisation, firmware's own load",
            natural["fraction"], "fraction",
            f"{natural['bytes_per_s']:,.0f} B/s (TELEMETRY 100 Hz + SIM_TRUTH 50 Hz + "
            f"heartbeat + status); {_loss_text(natural)}")
    sec.add(f"rtt_p50_ms_{tag}", f"{baud} baud: PARAM_GET round trip p50", p50, "ms",
            f"{len(rt['rtt_ms'])} round trips through Link.param_get at random phases, "
            f"firmware's own load; wire time of request + PARAM_VALUE + ACK "
            f"({sum(rt['sizes'] or (0,))} B) = {wire_ms:.2f} ms")
    target = wire_ms + 2 * SERVO_PERIOD_MS + RTT_SLACK_MS
    sec.add(f"rtt_p99_ms_{tag}", f"{baud} baud: PARAM_GET round trip p99", p99, "ms",
            f"{len(rt['rtt_ms'])} round trips; max {max(rt['rtt_ms']):.1f} ms; "
            f"{rt['retransmitted']} retransmitted; target = wire {wire_ms:.2f} ms + 2 servo "
            f"periods + {RTT_SLACK_MS:g} ms", ("<", round(target, 1)))
    sec.add(f"rtt_p50_vs_wire_{tag}", f"{baud} baud: round trip p50 / wire time",
            p50 / wire_ms if wire_ms else None, "x",
            f"p50 - wire = {p50 - wire_ms:.1f} ms (servo-period alignment, see below)")
    sec.add(f"rtt_p99_vs_wire_{tag}", f"{baud} baud: round trip p99 / wire time",
            p99 / wire_ms if wire_ms else None, "x", f"p99 - wire = {p99 - wire_ms:.1f} ms")
    return {"natural": natural, "saturated": saturated,
            "round_trips": {"p50_ms": p50, "p99_ms": p99,
                            "mean_ms": statistics.fmean(rt["rtt_ms"]),
                            "wall_p50_ms": percentile(rt["wall_ms"], 50),
                            "count": len(rt["rtt_ms"]), "retransmitted": rt["retransmitted"],
                            "frame_bytes": rt["sizes"], "wire_ms": wire_ms}}


def run(quick: bool) -> Section:
    sec = Section("link", "Link: ground station over a pty at emulated baud rates, real time")
    for baud in BAUDS:
        sec.details[str(baud)] = _one_baud(baud, quick, sec)
        saturated = sec.details[str(baud)]["saturated"]
        dropped = sum(w["host_buffer_dropped"] for w in saturated)
        if dropped and not any(w["tx_overflows"] for w in saturated):
            sec.notes.append(
                f"At {baud} baud the frames lost while saturated are bytes the emulator's own "
                f"host buffer dropped ({dropped} bytes, `host_buffer.dropped_full`): the "
                "firmware's TX queue never overflowed and the host read everything it was "
                "sent. A diagnosis run (counting EmulatorServer's periods between two port "
                "services) found the drops exactly where five or more servo periods ran "
                "between two services, i.e. when the emulator catches up after its thread was "
                "descheduled; the 4 KiB buffer holds "
                f"{4096 / (baud / 10 * 0.01):.1f} periods of line time at this baud.")
    sec.notes.append(
        "Throughput counts every byte the host's Link received (StreamDecoder.stats.bytes) "
        "over each window; capacity is baud / 10 bytes per second. Saturation keeps the "
        "firmware's TX queue above three servo periods of line time with extra TELEMETRY "
        "frames sent through the firmware's own TX path (`benchmarks/serve.py`), in a 4 KiB "
        "TX buffer; loss is counted at both ends (host: sequence gaps and bad frames; "
        "emulator: firmware TX overflows and bytes its host buffer dropped).")
    sec.notes.append(
        "Round trips: host bytes read by the emulator go on its line in the servo period that "
        "ran last, and the firmware parses them at the next period boundary, as a board does, "
        "so 0-10 ms (5 ms on average) above the wire time is the design's floor at any baud, "
        "before the scheduling of three processes' threads on a shared machine; the "
        "target allows two servo periods and 5 ms above the wire time. (Until issue 17 the "
        "bytes went on the line at the start of the next period to run and were parsed one "
        "period later: 10-20 ms above the wire time.) The ratio to the wire time therefore "
        "grows with the baud rate. `python -m benchmarks.rtt_trace` splits round trips into "
        "the emulator's read, the period that parsed the request, the answer's place in the "
        "TX queue (behind at most one TELEMETRY and one SIM_TRUTH, SPEC §8), the emulator's "
        "write and the host's wake-up: what is neither the wire nor the period boundary is "
        "the wake-up of the emulator's and the host's threads, each through the kernel's tty "
        "work. The emulator writes each frame when its delimiter is due (before issue 17: "
        "bursts at least 1 ms apart).")
    return sec
