"""``firmware-emulator``: the emulated LPC2294 gyro module on a virtual serial port.

Process contract (the ground station relies on it): the first line on stdout is the port to
open, the pty slave path (``/dev/pts/N``) or with ``--tcp PORT`` the URL
``socket://127.0.0.1:PORT``; nothing else is written to stdout. Logs go to stderr. The emulator
then serves until SIGTERM or SIGINT and exits 0; SIGUSR1 toggles a cut link. Wrong arguments
print the usage and exit 2; a port that cannot be opened exits 1.
"""

from __future__ import annotations

import argparse
import logging
import os
import select
import signal
import sys
from collections.abc import Callable, Sequence
from typing import IO, Any

from firmware_emulator.errors import EmulatorError
from firmware_emulator.runtime.clock import describe_speedup, parse_speedup
from firmware_emulator.runtime.errors import EmulatorRuntimeError, RuntimeConfigError
from firmware_emulator.runtime.faults import FaultConfig, FaultDirection
from firmware_emulator.runtime.lockstep import HOST_GONE_S, LOCKSTEP_WINDOW_MS
from firmware_emulator.runtime.uart import FIFO_DEPTH
from protocol import argtypes
from protocol.heap import freeze_long_lived

log = logging.getLogger("firmware_emulator")

_SIGNALS = {signal.SIGINT, signal.SIGTERM, signal.SIGUSR1}


def _speedup(text: str) -> float | None:
    try:
        return parse_speedup(text)
    except RuntimeConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


_PROBABILITY = argtypes.probability()


def _non_negative(unit: str) -> Callable[[str], float]:
    return argtypes.number(0.0, None, unit)


def _positive(unit: str) -> Callable[[str], float]:
    return argtypes.number(0.0, None, unit, lo_open=True)


def build_parser() -> argparse.ArgumentParser:
    parser = argtypes.ArgumentParser(
        prog="firmware-emulator",
        description="Emulate the LPC2294 gyro control module and its robot on a virtual serial "
                    "port (a pty, or TCP with --tcp). Prints the port to open as the first line "
                    "of stdout, then serves until SIGTERM/SIGINT (exit 0). SIGUSR1 toggles a "
                    "cut link. Logs go to stderr.",
        epilog="Times of --fault-cut-* are device time, so they hold at any speed-up. "
               "Subcommand: 'firmware-emulator simulate --help' runs the paper's experiments "
               "in-process.")
    serve = parser.add_argument_group("serving")
    serve.add_argument("--baud", type=argtypes.integer(50, 20_000_000, "baud"), default=115200,
                       metavar="N",
                       help="UART rate in bit/s, 8N1, which paces both directions "
                            "(default: 115200 = 11520 bytes/s). The client may open the port "
                            "at any standard baud; only this option sets the pacing.")
    serve.add_argument("--speedup", type=_speedup, default=1.0, metavar="X|max",
                       help="device seconds per wall second: 1 = real time (default), e.g. 10, "
                            "or 'max' (as fast as possible). Faster than real time the device "
                            f"runs at most {LOCKSTEP_WINDOW_MS} ms of device time ahead of the "
                            "host's HEARTBEAT.echo_time_ms (lockstep, SPEC section 7), unless "
                            f"no valid host frame arrived for {HOST_GONE_S * 1000:.0f} ms of "
                            "wall time.")
    serve.add_argument("--no-lockstep", dest="lockstep", action="store_false",
                       help="accelerated modes: do not wait for the host's echo (default: wait)")
    serve.add_argument("--tcp", type=argtypes.integer(0, 65535), default=None, metavar="PORT",
                       help="serve on 127.0.0.1:PORT for pyserial socket:// URLs instead of a "
                            "pty (one client at a time; 0 picks a free port)")
    serve.add_argument("--seed", type=argtypes.integer(0, 2**63 - 1), default=0, metavar="N",
                       help="seed of the device's random error model (default: 0)")
    serve.add_argument("--telemetry-rate", type=argtypes.integer(0, 100, "Hz"), default=None,
                       metavar="HZ",
                       help="TELEMETRY rate in Hz at boot, 0 = off (default: the firmware's "
                            "parameter default, 100 Hz)")
    serve.add_argument("--isr-interval-us", type=_positive("µs"), default=100.0, metavar="US",
                       help="interval of the firmware's UART receive interrupt in microseconds; "
                            f"bytes that find the {FIFO_DEPTH}-byte RX FIFO full are lost and "
                            "counted as overruns (default: 100 = one tick)")
    faults = parser.add_argument_group(
        "link faults (seeded, per byte, at the receiving end of the wire)")
    faults.add_argument("--fault-drop", type=_PROBABILITY, default=0.0, metavar="P",
                        help="probability that a byte is lost (default: 0)")
    faults.add_argument("--fault-flip", type=_PROBABILITY, default=0.0, metavar="P",
                        help="probability that a byte has one random bit inverted (default: 0)")
    faults.add_argument("--fault-dup", type=_PROBABILITY, default=0.0, metavar="P",
                        help="probability that a byte is received twice (default: 0)")
    faults.add_argument("--fault-delay-ms", type=_non_negative("ms"), default=0.0, metavar="MS",
                        help="extra latency of every byte in ms of device time, order kept "
                             "(default: 0)")
    faults.add_argument("--fault-dir", choices=[d.value for d in FaultDirection],
                        default=FaultDirection.BOTH.value,
                        help="direction of drops, flips, duplicates and delay "
                             "(default: both)")
    faults.add_argument("--fault-seed", type=argtypes.integer(0, 2**63 - 1), default=None,
                        metavar="N",
                        help="seed of the fault generator (default: the --seed value)")
    faults.add_argument("--fault-cut-at", type=_non_negative("s"), default=None, metavar="S",
                        help="cut the link (nothing passes either way) at this device time in "
                             "seconds (default: never)")
    faults.add_argument("--fault-cut-for", type=_positive("s"), default=None, metavar="S",
                        help="length of that cut in device seconds (default: for good)")
    out = parser.add_argument_group("logging (stderr)")
    verbosity = out.add_mutually_exclusive_group()
    verbosity.add_argument("-q", "--quiet", action="store_true",
                           help="only warnings and errors")
    verbosity.add_argument("-v", "--verbose", action="store_true", help="debug messages")
    _add_arm(parser)
    _add_error_model(parser)
    _add_simulate(parser)
    return parser


def _add_arm(parser: argparse.ArgumentParser) -> None:
    arm = parser.add_argument_group(
        "firmware (arm: the ARM image on the emulated LPC2294, register level)")
    from firmware_emulator.config import DEFAULT_FIRMWARE, FIRMWARES

    arm.add_argument("--firmware", choices=(*FIRMWARES, "arm"), default=DEFAULT_FIRMWARE,
                     help="what runs on the device: 'model' (the Python reference firmware), "
                          "'native' (the C firmware built for this host, software in the "
                          "loop) or 'arm' (the C firmware's ARM image, instruction by "
                          "instruction on unicorn, with UM10114 peripheral models: processor "
                          f"in the loop) (default: {DEFAULT_FIRMWARE})")
    arm.add_argument("--elf", default=None, metavar="PATH",
                     help="--firmware arm: the image to run (default: "
                          "firmware/build/lpc2294/gyrobot.elf, what `make firmware` built)")
    arm.add_argument("--trace-mmio", default=None, metavar="FILE",
                     help="--firmware arm: write every peripheral register access with its "
                          "device time to FILE")
    arm.add_argument("--hang-ms", type=argtypes.integer(10, 3_600_000, "ms"), default=500,
                     metavar="MS",
                     help="--firmware arm: report a hang when no servo period began for this "
                          "long in device time (default: 500)")


def _add_error_model(parser: argparse.ArgumentParser) -> None:
    try:
        from firmware_emulator.config import add_error_model_args
    except ImportError:  # pragma: no cover - the config module is another helper's
        return
    add_error_model_args(parser)


def _add_simulate(parser: argparse.ArgumentParser) -> None:
    try:
        from firmware_emulator.simulate import add_simulate_parser
    except ImportError:  # pragma: no cover - not there yet
        return
    sub = parser.add_subparsers(dest="command", metavar="{simulate}")
    add_simulate_parser(sub)


def _configure_logging(args: argparse.Namespace) -> None:
    level = logging.WARNING if args.quiet else logging.DEBUG if args.verbose else logging.INFO
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(level)


def fault_config_from_args(args: argparse.Namespace) -> FaultConfig:
    return FaultConfig(drop=args.fault_drop, flip=args.fault_flip, dup=args.fault_dup,
                       delay_ms=args.fault_delay_ms,
                       seed=args.seed if args.fault_seed is None else args.fault_seed,
                       direction=args.fault_dir, cut_at_s=args.fault_cut_at,
                       cut_for_s=args.fault_cut_for)


def _serve(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    from firmware_emulator.config import config_from_args
    from firmware_emulator.errors import ConfigError
    from firmware_emulator.runtime.server import EmulatorServer

    try:
        faults = fault_config_from_args(args)
        config = config_from_args(args)
    except (ConfigError, RuntimeConfigError) as exc:
        parser.error(str(exc))  # exits 2
    # Any thread may take a process signal (numpy's OpenBLAS worker exists before we run, with
    # nothing blocked, and a SIGUSR1 it took would kill the process by default), so each signal
    # gets a no-op handler and its number arrives on a pipe that the main thread selects on.
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_r, False)
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w, warn_on_full_buffer=False)
    for signo in _SIGNALS:
        signal.signal(signo, _no_op)
    factory, trace = _device_factory(args)
    try:
        server = EmulatorServer(config, baud=args.baud, speedup=args.speedup,
                                tcp_port=args.tcp, faults=faults,
                                isr_interval_us=args.isr_interval_us, lockstep=args.lockstep,
                                device_factory=factory)
        freeze_long_lived()  # a full collection would stall the served device's clock
        address = server.start()
    except (EmulatorRuntimeError, EmulatorError) as exc:
        log.error("%s", exc)  # an ArmFault's text is its whole report
        if trace is not None:
            trace.close()
        return 1
    sys.stdout.write(address + "\n")
    sys.stdout.flush()
    log.info("speed-up %s, seed %d; SIGUSR1 toggles a cut link", describe_speedup(args.speedup),
             args.seed)
    code = 0
    try:
        stop = False
        while not stop:
            ready, _, _ = select.select([wake_r], [], [], 0.5)
            if not ready:
                if not server.running:  # the clock thread died: its error is logged
                    code = 1
                    break
                continue
            for signo in os.read(wake_r, 64):
                if signo == signal.SIGUSR1:
                    at_s = server.device.time_ms / 1000  # the clock thread keeps running
                    on = server.link.toggle_cut()
                    log.warning("link %s by SIGUSR1 at device time %.3f s",
                                "cut" if on else "restored", at_s)
                elif signo in _SIGNALS:
                    log.info("%s: stopping", signal.Signals(signo).name)
                    stop = True
                    break
    finally:
        server.stop()
        if trace is not None:
            trace.close()
        signal.set_wakeup_fd(-1)
        os.close(wake_r)
        os.close(wake_w)
    return code


def _device_factory(args: argparse.Namespace) -> tuple[Any, IO[str] | None]:
    """The device the server runs for --firmware (None: the server's default, the model)."""
    if getattr(args, "firmware", "model") != "arm":
        return None, None
    from firmware_emulator.arm import ArmDevice

    trace = open(args.trace_mmio, "w", encoding="utf-8") if args.trace_mmio else None  # noqa: SIM115

    def make(config: Any) -> ArmDevice:
        return ArmDevice(config, elf=args.elf, host_baud=args.baud, trace_mmio=trace,
                         hang_ms=args.hang_ms)

    return make, trace


def _no_op(signo: int, frame: object) -> None:
    """The signal's number has already gone down the wake-up pipe; nothing else to do."""


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _configure_logging(args)
    func = getattr(args, "func", None)
    if getattr(args, "command", None) is not None and func is not None:
        return int(func(args) or 0)
    return _serve(parser, args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
