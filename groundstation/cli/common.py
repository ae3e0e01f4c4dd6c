"""Shared CLI pieces: connection options, a session context, output and progress helpers."""

from __future__ import annotations

import argparse
import contextlib
import json
import shlex
import signal
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from groundstation.cli.linkreport import LinkWatch
from groundstation.errors import GroundStationError
from groundstation.link import DEFAULT_BAUD, EmbeddedTransport, Link, make_transport
from groundstation.recording import Recorder, default_path
from protocol import argtypes
from protocol.heap import freeze_long_lived

#: A duration in seconds, > 0 (the shared wording of protocol.argtypes).
positive_seconds = argtypes.number(0.0, None, "s", lo_open=True, what="a duration")


def add_connection_options(p: argparse.ArgumentParser, *, suppress: bool) -> None:
    """--port/--baud/--speedup/--seed/--emulator-args.

    Sub-commands declare them with SUPPRESS defaults so that ``groundstation --port X run ...``
    and ``groundstation run ... --port X`` both work (argparse would otherwise let the
    sub-parser's default overwrite the value given before the sub-command).
    """
    def d(value: Any) -> Any:
        return argparse.SUPPRESS if suppress else value

    g = p.add_argument_group("device")
    g.add_argument("--port", default=d(None),
                   help="serial device or pyserial URL (/dev/ttyUSB0, socket://host:port); "
                   "default: start the embedded emulator")
    g.add_argument("--baud", type=argtypes.integer(50, 20_000_000, "baud"), default=d(DEFAULT_BAUD),
                   help=f"baud rate (default {DEFAULT_BAUD})")
    g.add_argument("--speedup", type=argtypes.speedup(), default=d(1.0),
                   help="embedded emulator: speed-up factor or 'max' (default 1)")
    g.add_argument("--seed", type=argtypes.integer(0, 2**63 - 1), default=d(0),
                   help="embedded emulator: random seed (default 0)")
    g.add_argument("--emulator-args", default=d(""), metavar="ARGS",
                   help="embedded emulator: extra options, one quoted string "
                   "(e.g. \"--fault-drop 0.02 --wheel-ratio 1.005\"; \"--firmware model\" "
                   "runs the Python reference model instead of the C firmware)")


def add_output_options(p: argparse.ArgumentParser, *, suppress: bool) -> None:
    p.add_argument("--json", action="store_true",
                   default=argparse.SUPPRESS if suppress else False,
                   help="print results as JSON")


def opt(args: argparse.Namespace, name: str, default: Any = None) -> Any:
    return getattr(args, name, default)


class Terminated(SystemExit):
    """SIGTERM: unwinds like Ctrl-C so recordings are finished and the emulator stopped."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated(128 + signum)


def install_signal_handlers() -> None:
    with contextlib.suppress(ValueError):  # not in the main thread (tests): leave as is
        signal.signal(signal.SIGTERM, _on_sigterm)


@dataclass
class Session:
    link: Link
    recorder: Recorder | None
    watch: LinkWatch

    @property
    def store(self):  # noqa: ANN201 - a Store
        return self.link.store


def command_line() -> str:
    return shlex.join(["groundstation", *sys.argv[1:]])


def add_force_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true",
                   help="overwrite an existing output (default: refuse)")


def _size(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 1e6 else f"{n / 1e3:.0f} kB" if n >= 1e3 else f"{n} B"


def refuse_existing(path: Path, force: bool) -> None:
    """Refuse to overwrite a file unless ``--force``: a rerun of the same command line must not
    destroy the previous run's recording."""
    if force or not path.exists() or path.is_char_device():  # /dev/null, /dev/full: no data
        return
    if path.is_dir():
        raise fail(f"{path}: is a directory")
    raise fail(f"{path} already exists ({_size(path.stat().st_size)}); add --force to "
               "overwrite it, or give another name")


def refuse_csv_directory(directory: Path, force: bool) -> None:
    """Refuse to export into a directory that already holds CSVs (unless ``--force``)."""
    if force or not directory.is_dir():
        return
    existing = sorted(directory.glob("*.csv"))
    if existing:
        raise fail(f"{directory} already holds {len(existing)} CSV file"
                   f"{'s' if len(existing) > 1 else ''} ({existing[0].name}, ...); add --force "
                   "to overwrite them, or export into an empty directory")


def recording_path(value: str | None, label: str) -> Path | None:
    if value is None:
        return None
    if value == "":
        return default_path(label)
    return Path(value)


@contextlib.contextmanager
def session(args: argparse.Namespace, *, record: Path | None = None,
            label: str = "session") -> Iterator[Session]:
    """Connect (and record) for the length of a ``with`` block; always cleans up."""
    install_signal_handlers()
    transport = make_transport(opt(args, "port"), opt(args, "baud", DEFAULT_BAUD),
                               speedup=opt(args, "speedup", 1.0), seed=opt(args, "seed", 0),
                               emulator_args=shlex.split(opt(args, "emulator_args", "") or ""))
    recorder = (Recorder(record, command_line=command_line(), on_write_error=warn)
                if record is not None else None)
    watch = LinkWatch()
    link = Link(transport, listeners=[watch, *([recorder] if recorder is not None else [])])
    freeze_long_lived()  # before the link's threads: a full collection stalls all of them
    try:
        link.open()
        if recorder is not None:
            if isinstance(transport, EmbeddedTransport):
                recorder.add_metadata("emulator", transport.emulator.metadata())
            record_params(link, recorder)
        yield Session(link, recorder, watch)
    finally:
        try:
            link.close()
        finally:
            if recorder is not None:
                recorder.close()


def record_params(link: Link, recorder: Recorder) -> None:
    """Put the device's parameter table in force at the start into the recording's metadata."""
    try:
        result = link.param_list().wait(10)
    except (GroundStationError, TimeoutError):
        return  # a lossy or slow link: the PARAM_VALUE frames are in the recording anyway
    values = {pv.name: f"{pv.value * 10.0 ** pv.scale_exp:g} {pv.unit}".rstrip()
              for pv in sorted(result.param_values, key=lambda pv: pv.index)}
    recorder.add_metadata("device_params", values)


def emit(args: argparse.Namespace, data: Any, text: str | None = None,
         out: TextIO | None = None) -> None:
    """Print ``data`` as JSON with --json, else ``text`` (or a default rendering)."""
    out = out or sys.stdout
    if opt(args, "json", False):
        out.write(json.dumps(data, indent=2, default=str) + "\n")
    else:
        out.write((text if text is not None else str(data)) + "\n")
    out.flush()


class Progress:
    """One progress line on stderr: rewritten in place on a terminal, else every 10 %."""

    def __init__(self, enabled: bool, stream: TextIO | None = None) -> None:
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = self.stream.isatty()
        self._last_decile = -1
        self._shown = False

    def update(self, fraction: float, text: str) -> None:
        if not self.enabled:
            return
        if self.tty:
            self.stream.write(f"\r{text:<70}")
            self._shown = True
        else:
            decile = int(max(0.0, min(1.0, fraction)) * 10)
            if decile == self._last_decile:
                return
            self._last_decile = decile
            self.stream.write(text + "\n")
        self.stream.flush()

    def done(self) -> None:
        if self.enabled and self.tty and self._shown:
            self.stream.write("\n")
            self.stream.flush()


#: Exit status of a command that did its work but whose recording is incomplete (disk full).
EXIT_RECORDING_INCOMPLETE = 3


def warn(message: str) -> None:
    """One warning line on stderr (on a line of its own if a progress line is showing)."""
    sys.stderr.write(f"\ngroundstation: warning: {message}\n" if sys.stderr.isatty()
                     else f"groundstation: warning: {message}\n")
    sys.stderr.flush()


def recording_outcome(recorder: Recorder | None, status: int) -> tuple[int, str]:
    """The exit status and the closing line about the recording (``""`` if none)."""
    if recorder is None:
        return status, ""
    if recorder.write_error is not None:
        return (status or EXIT_RECORDING_INCOMPLETE,
                f"  recording INCOMPLETE: {recorder.path}: {recorder.write_error} "
                f"(groundstation recover {recorder.path} FIXED.mcap)")
    return status, f"  recorded to {recorder.path}"


def fail(message: str) -> GroundStationError:
    return GroundStationError(message)
