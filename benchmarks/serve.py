"""The emulator served on a pty in a child process, for the link and emulator benchmarks.

``python -m benchmarks.serve --baud 115200 [--speedup max] [--fill]`` prints the pty path on its
first line, then answers commands read from stdin, one per line, with one JSON line each:
``stats`` (the server's and the firmware's counters), ``fill on`` / ``fill off``, ``quit``.
The ground station runs the emulator as a separate process too (``EmbeddedEmulator``), so the
host under test and the emulator do not share an interpreter lock here either.

``--fill`` builds a :class:`FillingDevice`: after each servo period it queues extra TELEMETRY
frames through the firmware's own transmit path (``Firmware._send``: the firmware's sequence
numbers, TX queue and overflow accounting) while the queue holds less than ``fill_bytes`` and
the frame fits, so the UART is never idle. The real firmware's own output tops out far below a
fast line's capacity (100 Hz telemetry is about 7 kB/s), so this is the only way to keep the
device-to-host line saturated without making the firmware drop frames.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from firmware_emulator.config import EmulatorConfig
from firmware_emulator.device import Device
from firmware_emulator.server import EmulatorServer
from protocol import Telemetry, u32


class FillingDevice(Device):
    """A Device whose TX queue is topped up with TELEMETRY frames when ``fill`` is on."""

    def __init__(self, config: EmulatorConfig, fill_bytes: int) -> None:
        super().__init__(config)
        self.fill = False
        self.fill_bytes = fill_bytes
        self.filler_frames = 0

    def advance(self, periods: int = 1) -> None:
        super().advance(periods)
        if not self.fill:
            return
        fw = self.firmware
        tx = fw.tx
        template = Telemetry(time_ms=u32(self.time_ms))
        size = 51  # a TELEMETRY frame on the wire: 5 + 42 + 2 bytes, +1 for COBS, +1 delimiter
        while tx.pending < self.fill_bytes and tx.fits(size, True):
            if not fw._send(template):  # the firmware's own path: its seq, queue, counters
                break
            self.filler_frames += 1


class ServedEmulator:
    """The host's handle on a ``benchmarks.serve`` child process (a context manager)."""

    def __init__(self, baud: int, *, speedup: str = "1", fill: bool = False,
                 tx_buffer: int = 1024, seed: int = 1, telemetry_rate: int = 100) -> None:
        root = Path(__file__).resolve().parent.parent
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(x for x in (str(root), env.get("PYTHONPATH")) if x)
        argv = [sys.executable, "-m", "benchmarks.serve", "--baud", str(baud), "--speedup",
                speedup, "--tx-buffer", str(tx_buffer), "--seed", str(seed),
                "--telemetry-rate", str(telemetry_rate)]
        if fill:
            argv.append("--fill")
        self.baud = baud
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True, cwd=root, env=env)
        assert self.proc.stdout is not None
        self.path = self.proc.stdout.readline().strip()
        if not self.path:
            self.close()
            raise RuntimeError("the emulator child printed no port")

    def ask(self, command: str) -> dict[str, Any]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                assert self.proc.stdin is not None
                self.proc.stdin.write("quit\n")
                self.proc.stdin.close()
                self.proc.wait(10)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait(5)

    def __enter__(self) -> ServedEmulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _stats(server: EmulatorServer) -> dict[str, Any]:
    dev = server.device
    fw = dev.firmware
    out = server.stats()
    out["firmware"] = {"frames_tx": fw.link.frames_tx, "bytes_tx": fw.link.bytes_tx,
                       "tx_overflows": fw.link.tx_overflows, "tx_pending": fw.tx.pending,
                       "filler_frames": getattr(dev, "filler_frames", 0)}
    out["device_time_ms"] = dev.time_ms
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.serve")
    p.add_argument("--baud", type=int, default=115200)
    p.add_argument("--speedup", default="1")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--fill", action="store_true", help="build a FillingDevice (fill off at first)")
    p.add_argument("--tx-buffer", type=int, default=1024)
    p.add_argument("--telemetry-rate", type=int, default=100)
    args = p.parse_args(argv)
    # the model: the filler and the counters above go through its Python TX path and link
    # counters, which the native firmware keeps in C
    config = EmulatorConfig(seed=args.seed, tx_buffer_bytes=args.tx_buffer, firmware="model",
                            params={"telemetry_rate": args.telemetry_rate})
    line_bytes_per_period = args.baud / 10 * 0.01
    fill_bytes = int(min(3 * line_bytes_per_period + 128, args.tx_buffer * 3 // 4 - 64))
    factory = (lambda cfg: FillingDevice(cfg, fill_bytes)) if args.fill else None
    server = EmulatorServer(config, baud=args.baud, speedup=args.speedup,
                            device_factory=factory)
    path = server.start()
    print(path, flush=True)
    try:
        for line in sys.stdin:
            cmd = line.strip()
            if cmd == "quit":
                break
            if cmd in ("fill on", "fill off"):
                server.device.fill = cmd == "fill on"
                print(json.dumps({"fill": cmd == "fill on", "fill_bytes": fill_bytes}),
                      flush=True)
            elif cmd == "stats":
                print(json.dumps(_stats(server)), flush=True)
            else:
                print(json.dumps({"error": f"unknown command {cmd!r}"}), flush=True)
    finally:
        server.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
