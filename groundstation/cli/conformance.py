"""``groundstation conformance``: check a device against SPEC.md and print a pass/fail table."""

from __future__ import annotations

import argparse
import json
import shlex
import sys

from groundstation.cli.common import add_connection_options, add_output_options, opt
from groundstation.conformance.checks import CHECKS
from groundstation.conformance.runner import CheckResult, render_table, run_suite
from groundstation.link import DEFAULT_BAUD, make_transport


def register(sub: argparse._SubParsersAction) -> None:
    names = ", ".join(c.name for c in CHECKS)
    p = sub.add_parser(
        "conformance", help="check a device (default: the embedded emulator) against SPEC.md",
        description="Run the protocol conformance suite against the device on --port (or the "
        "embedded emulator) and print a pass/fail table; the exit status is 1 if any check "
        f"fails. Checks: {names}.")
    add_connection_options(p, suppress=True)
    add_output_options(p, suppress=True)
    p.add_argument("--check", action="append", metavar="NAME", dest="checks",
                   choices=[c.name for c in CHECKS],
                   help="run only this check (repeatable); handshake and param-list always "
                   "run, and calibrate before any check that moves the robot")
    p.add_argument("--timeout", type=float, default=1.0, metavar="S",
                   help="wall-clock seconds to wait for one reply (default 1)")
    p.add_argument("--move-timeout", type=float, default=30.0, metavar="S",
                   help="wall-clock seconds to wait for a short move (default 30)")
    p.set_defaults(func=cmd_conformance)


def cmd_conformance(args: argparse.Namespace) -> int:
    transport = make_transport(opt(args, "port"), opt(args, "baud", DEFAULT_BAUD),
                               speedup=opt(args, "speedup", 1.0), seed=opt(args, "seed", 0),
                               emulator_args=shlex.split(opt(args, "emulator_args", "") or ""))
    as_json = bool(opt(args, "json", False))

    def progress(r: CheckResult) -> None:
        if not as_json:
            sys.stderr.write(f"  {r.name}: {r.status}\n")

    results = run_suite(transport, only=args.checks, timeout=args.timeout,
                        move_timeout=args.move_timeout, on_result=progress)
    failed = any(r.status == "fail" for r in results)
    if as_json:
        print(json.dumps({"port": transport.name, "passed": not failed,
                          "results": [r.as_dict() for r in results]}, indent=1))
    else:
        print(f"conformance of {transport.name}")
        print(render_table(results))
    return 1 if failed else 0
