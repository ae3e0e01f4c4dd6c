"""``groundstation``: the command line. With no sub-command it opens the terminal UI.

Exit status: 0 success, 1 an error (one line on stderr), 2 wrong arguments (usage on stderr),
3 the command did its work but its recording is incomplete (a write failed: the disk full),
128+N when stopped by signal N (recordings are still finished).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from groundstation.cli import conformance, device, logs, reproduce, run
from groundstation.cli.common import Terminated, add_connection_options, add_output_options
from groundstation.errors import GroundStationError
from protocol.argtypes import ArgumentParser

PROG = "groundstation"


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(
        prog=PROG,
        description="Ground station for the gyro-stabilised robot. Without a sub-command it "
        "opens the terminal UI. Without --port every command runs against the embedded "
        "emulator.",
        epilog="Examples: groundstation run straight --distance 10 --speed 0.48 --speedup max "
        "--record logs/s.mcap; groundstation info logs/s.mcap; groundstation replay "
        "logs/s.mcap --speed 10")
    add_connection_options(parser, suppress=False)
    add_output_options(parser, suppress=False)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    run.register(sub)
    device.register(sub)
    logs.register(sub)
    conformance.register(sub)
    reproduce.register(sub)
    return parser


def run_ui(args: argparse.Namespace) -> int:
    try:
        from groundstation.ui.app import run_app  # type: ignore[import-not-found]
    except ImportError as exc:
        sys.stderr.write(f"{PROG}: the terminal UI is not available ({exc}); use a sub-command "
                         f"(see '{PROG} --help')\n")
        return 1
    return int(run_app(args) or 0)


def _stop_line(exc: BaseException) -> str:
    """"; robot stopped: CMD_STOP acknowledged ..." when a run was interrupted mid-move."""
    outcome = getattr(exc, "stop_outcome", None)
    return f"; {outcome}" if outcome is not None else ""


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command is None:
            return run_ui(args)
        return int(args.func(args))
    except GroundStationError as exc:
        sys.stderr.write(f"{PROG}: error: {exc}\n")
        return 1
    except KeyboardInterrupt as exc:
        sys.stderr.write(f"{PROG}: interrupted{_stop_line(exc)}\n")
        return 130
    except Terminated as exc:
        sys.stderr.write(f"{PROG}: terminated{_stop_line(exc)}\n")
        raise
    except BrokenPipeError:
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
