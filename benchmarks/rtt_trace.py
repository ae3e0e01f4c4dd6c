"""Where a PARAM_GET round trip's time goes: a diagnosis, not one of the benchmark's figures.

``PYTHONPATH=$PWD .venv/bin/python -m benchmarks.rtt_trace [--baud 115200] [--trips 200]``

The emulator runs in a child process (this module with ``--child``: ``benchmarks.serve`` with
its runtime's methods wrapped to take timestamps), the host is a :class:`Link` in this process,
and both read the same monotonic clock. For each round trip (sent at a random phase of the
servo period, as the link benchmark does) it splits the time into:

- ``to_read``: the host's write of the request until the emulator's port read that took it in
  (the pty hands bytes over through the kernel's tty work, then the emulator's thread wakes);
- ``read_to_parse``: that read until the servo period that parsed it started (0-10 ms by
  design: a board parses at the period boundary after the bytes arrived), plus lateness;
- ``queue_ms``: device time from that period's start until the ACK's last byte is due at the
  host (its own and PARAM_VALUE's wire time, behind the frame already on the wire: control
  frames go ahead of queued TELEMETRY and SIM_TRUTH, SPEC section 10);
- ``parse_to_write``: wall time from the period's start to the port write with the ACK's last
  byte (``queue_ms`` plus the emulator's write scheduling);
- ``write_to_host``: that write until the host's reader thread had the chunk (the tty work and
  the reader's wake-up; the round trip ends there);
- ``caller_wake``: the round trip's end until the waiting caller ran again (not in the figure).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import time
from bisect import bisect_right
from pathlib import Path
from typing import Any

from benchmarks.timing import percentile

PHASES = ("rtt", "to_read", "read_to_parse", "queue_ms", "parse_to_write", "write_to_host",
          "caller_wake")


def _child(argv: list[str]) -> int:
    """The emulator of benchmarks.serve, its port reads, periods, ACKs and writes timed;
    the command ``trace`` prints them as one JSON line."""
    from benchmarks import serve
    from firmware_emulator.runtime import engine as engine_mod
    from firmware_emulator.runtime import outqueue as outqueue_mod
    from protocol import Ack, Frame, ParamGet, StreamDecoder

    mono = time.monotonic
    trace: dict[str, list[Any]] = {"read": [], "parse": [], "ack": [], "write": []}
    rx_frames, tx_frames = StreamDecoder(), StreamDecoder()
    engine_cls, queue_cls = engine_mod.LinkEngine, outqueue_mod.OutQueue
    feed_host, take, step = engine_cls.feed_host, engine_cls._take, engine_cls.step
    push, consume = queue_cls.push, queue_cls.consume
    period = {"wall": 0.0, "tick": 0}

    def traced_feed_host(self: Any, data: bytes) -> None:
        trace["read"].append(mono())
        feed_host(self, data)

    def traced_step(self: Any) -> None:
        period["wall"], period["tick"] = mono(), self.device.tick
        step(self)

    def traced_take(self: Any, res: Any) -> bool:
        for item in rx_frames.feed(res.delivered) if res.delivered else ():
            if isinstance(item, Frame) and isinstance(item.msg, ParamGet):
                trace["parse"].append((item.msg.request_id, period["wall"], period["tick"]))
        return take(self, res)

    def traced_push(self: Any, times: Any, data: bytes) -> int:
        base = self.pushed
        start = 0
        for end in (i for i, b in enumerate(data) if b == 0):
            for item in tx_frames.feed(bytes(data[start:end + 1])):
                if isinstance(item, Frame) and isinstance(item.msg, Ack):
                    trace["ack"].append((item.msg.request_id, base + end, times[end]))
            start = end + 1
        tx_frames.feed(bytes(data[start:]))
        return push(self, times, data)

    def traced_consume(self: Any, n: int) -> None:
        trace["write"].append((mono(), self.written, self.written + n))
        consume(self, n)

    for cls, name, traced in ((engine_cls, "feed_host", traced_feed_host),
                              (engine_cls, "step", traced_step),
                              (engine_cls, "_take", traced_take), (queue_cls, "push", traced_push),
                              (queue_cls, "consume", traced_consume)):
        setattr(cls, name, traced)

    stdin = sys.stdin

    class Commands:
        def __iter__(self) -> Any:
            for line in stdin:
                if line.strip() == "trace":
                    print(json.dumps(trace), flush=True)
                    continue
                yield line

    setattr(sys, "stdin", Commands())  # noqa: B010 - serve.main reads sys.stdin
    return serve.main(argv)


def _split(host: list[tuple[int, float, float, float]], tr: dict[str, Any],
           baud: int) -> list[dict[str, float]]:
    reads = tr["read"]
    parsed = {rid: (wall, tick) for rid, wall, tick in tr["parse"]}
    acks = {rid: (index, due_u) for rid, index, due_u in tr["ack"]}
    writes = tr["write"]
    write_ends = [w[2] for w in writes]
    rows = []
    for rid, sent, rtt_ms, woke in host:
        if rid not in parsed or rid not in acks:
            continue
        i = bisect_right(reads, sent)
        read = reads[i] if i < len(reads) else None
        parse_wall, tick = parsed[rid]
        index, due_u = acks[rid]
        j = bisect_right(write_ends, index)
        write = writes[j][0] if j < len(writes) else None
        end = sent + rtt_ms / 1e3
        rows.append({
            "rtt": rtt_ms,
            "to_read": (read - sent) * 1e3 if read is not None else float("nan"),
            "read_to_parse": (parse_wall - read) * 1e3 if read is not None else float("nan"),
            "queue_ms": (due_u / (baud * 1e6) - tick * 1e-4) * 1e3,
            "parse_to_write": (write - parse_wall) * 1e3 if write is not None else float("nan"),
            "write_to_host": (end - write) * 1e3 if write is not None else float("nan"),
            "caller_wake": (woke - end) * 1e3,
        })
    return rows


def run(baud: int, trips: int) -> list[dict[str, float]]:
    from benchmarks.serve import ServedEmulator
    from groundstation.link import Link, SerialTransport

    class Traced(ServedEmulator):
        def __init__(self) -> None:
            root = Path(__file__).resolve().parent.parent
            env = dict(os.environ)
            env["PYTHONPATH"] = os.pathsep.join(
                x for x in (str(root), env.get("PYTHONPATH")) if x)
            self.baud = baud
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "benchmarks.rtt_trace", "--child", "--baud", str(baud),
                 "--speedup", "1", "--tx-buffer", "4096"],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=root, env=env)
            assert self.proc.stdout is not None
            self.path = self.proc.stdout.readline().strip()

    host: list[tuple[int, float, float, float]] = []
    with Traced() as emu:
        link = Link(SerialTransport(emu.path, baud))
        link.open()
        try:
            time.sleep(0.5)  # past the handshake's own traffic, as the link benchmark
            rng = random.Random(3)
            for _ in range(trips):
                time.sleep(rng.uniform(0.0, 0.010))  # a random phase of the servo period
                handle = link.param_get("kp")
                result = handle.wait(5)
                woke = time.monotonic()
                if result.rtt_ms is not None:
                    host.append((handle.request_id, handle.first_sent_wall, result.rtt_ms,
                                 woke))
            tr = emu.ask("trace")
        finally:
            link.close()
    return _split(host, tr, baud)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args[:1] == ["--child"]:
        return _child(args[1:])
    p = argparse.ArgumentParser(prog="python -m benchmarks.rtt_trace")
    p.add_argument("--baud", type=int, default=115200)
    p.add_argument("--trips", type=int, default=200)
    opts = p.parse_args(args)
    rows = run(opts.baud, opts.trips)
    print(f"{opts.baud} baud: {len(rows)} round trips, load average {os.getloadavg()[0]:.2f}")
    for key in PHASES:
        values = [r[key] for r in rows if r[key] == r[key]]
        if values:
            print(f"  {key:15s} p50 {percentile(values, 50):6.2f}  p90 "
                  f"{percentile(values, 90):6.2f}  p99 {percentile(values, 99):6.2f}  max "
                  f"{max(values):6.2f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
