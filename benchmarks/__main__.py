"""``python -m benchmarks [--quick] [--only NAME ...] [--out DIR]``: run, then write the results.

Each area runs in a child process of its own (``--child NAME``), so one area's threads, child
processes and garbage cannot slow the next one down, and an area that fails or hangs is reported
as such while the others still produce their figures. ``--only`` keeps the other areas' earlier
sections of ``results.json`` (each section names the command and machine that produced it).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

from benchmarks import AREAS
from benchmarks.report import (
    RESULTS_JSON,
    Section,
    load_results,
    machine_info,
    python_command,
    summary_table,
    write_results,
)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: wall-clock limit of one area's child process (full, quick)
AREA_TIMEOUT_S = {"codec": (240, 90), "link": (240, 90), "emulator": (900, 420),
                  "recording": (480, 120), "ui": (720, 120), "soak": (3600, 150)}


def _areas(only: list[str]) -> list[str]:
    if not only:
        return list(AREAS)
    wanted = [a.strip() for item in only for a in item.split(",") if a.strip()]
    unknown = [a for a in wanted if a not in AREAS]
    if unknown:
        raise SystemExit(f"unknown area(s) {', '.join(unknown)}; choose from {', '.join(AREAS)}")
    return [a for a in AREAS if a in wanted]


def _command(area: str | None, quick: bool) -> str:
    parts = [python_command(), "-m", "benchmarks"]
    if area is not None:
        parts += ["--only", area]
    if quick:
        parts.append("--quick")
    return " ".join(parts)


def run_child(area: str, quick: bool, out: Path) -> int:
    """Inside the child: measure one area and write its section as JSON to ``out``."""
    start = time.monotonic()
    machine = machine_info()
    try:
        module = importlib.import_module(f"benchmarks.{area}")
        section: Section = module.run(quick)
    except Exception as exc:  # reported in the table, never hidden
        section = Section(area, area, error=f"{type(exc).__name__}: {exc}")
        section.details["traceback"] = traceback.format_exc()
        traceback.print_exc()
    section.quick = quick
    section.duration_s = time.monotonic() - start
    section.command = _command(area, quick)
    section.machine = machine
    out.write_text(json.dumps(section.as_dict()), encoding="utf-8")
    return 0


def run_area(area: str, quick: bool) -> Section:
    """Run one area in a child process and read back its section."""
    limit = AREA_TIMEOUT_S[area][1 if quick else 0]
    with tempfile.TemporaryDirectory(prefix="bench-") as tmp:
        out = Path(tmp) / f"{area}.json"
        argv = [sys.executable, "-m", "benchmarks", "--child", area, "--child-out", str(out)]
        if quick:
            argv.append("--quick")
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
        start = time.monotonic()
        try:
            proc = subprocess.run(argv, cwd=ROOT, env=env, timeout=limit, check=False)
            code = proc.returncode
        except subprocess.TimeoutExpired:
            code = None
        if out.exists():
            return Section.from_dict(json.loads(out.read_text(encoding="utf-8")))
        why = (f"did not finish within {limit} s" if code is None
               else f"child process exited with status {code} and no results")
        return Section(area, area, error=why, quick=quick,
                       duration_s=time.monotonic() - start, command=_command(area, quick),
                       machine=machine_info())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.split(
        "\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="short windows and few rounds: a smoke run, not the figures")
    parser.add_argument("--only", action="append", default=[], metavar="NAME",
                        help=f"run only these areas (repeatable or comma-separated): "
                             f"{', '.join(AREAS)}")
    parser.add_argument("--out", type=Path, default=HERE,
                        help="directory for results.json and RESULTS.md (default: benchmarks/)")
    parser.add_argument("--list", action="store_true", help="list the areas and exit")
    parser.add_argument("--child", choices=AREAS, help=argparse.SUPPRESS)
    parser.add_argument("--child-out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.list:
        print("\n".join(AREAS))
        return 0
    if args.child:
        return run_child(args.child, args.quick, args.child_out)
    areas = _areas(args.only)
    started = time.monotonic()
    machine = machine_info()
    sections = load_results(args.out / RESULTS_JSON) if args.only else {}
    if args.only:  # keep only earlier sections of the same kind of run (quick or not)
        sections = {k: v for k, v in sections.items() if v.quick == args.quick}
    for area in areas:
        print(f"== {area}", file=sys.stderr, flush=True)
        sections[area] = run_area(area, args.quick)
    run = {"generated": machine["date"], "quick": args.quick,
           "command": _command(None, args.quick) + "".join(f" --only {a}" for a in
                                                           (areas if args.only else [])),
           "duration_s": round(time.monotonic() - started, 1), "machine": machine}
    json_path, md_path = write_results(args.out, sections, AREAS, run)
    print(summary_table([sections[a] for a in AREAS if a in sections]))
    print(f"\nwrote {json_path} and {md_path} in {run['duration_s']:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
