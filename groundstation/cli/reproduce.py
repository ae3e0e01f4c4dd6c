"""``groundstation reproduce``: rerun the paper's experiments through the whole stack.

Every run starts the embedded emulator on a virtual serial pair at ``--speedup max`` (lockstep),
so no hardware is needed; the report (``paper.md``), its figures and ``runs.csv`` go to
``--out``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from groundstation.cli.common import add_output_options, emit, opt
from groundstation.errors import GroundStationError
from protocol import argtypes

_AT_LEAST_ONE = argtypes.integer(1, None, what="a count")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce", help="rerun the paper's experiments on the emulator and write a report",
        description="Rerun the paper's experiments (straight runs, turns, polygons, dead-zone "
        "and gain sweeps, UMBmark) on the embedded emulator through the ground station and the "
        "protocol, N seeded runs each, and write paper.md, PNG figures and runs.csv.")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="output directory (created if missing)")
    p.add_argument("--runs", type=_AT_LEAST_ONE, default=20, metavar="N",
                   help="seeded repetitions of every setting (default 20, as Options.runs: "
                   "the verdicts are 95 %% confidence intervals over the seeds)")
    p.add_argument("--quick", action="store_true",
                   help="a reduced smoke test: one seed, shorter distances, fewer angles")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="first seed; repetitions use S, S+1, ... (default 0)")
    p.add_argument("--jobs", type=_AT_LEAST_ONE, default=2, metavar="J",
                   help="emulator sessions at a time (default 2)")
    p.add_argument("--no-figures", action="store_true", help="write no PNG figures")
    add_output_options(p, suppress=True)
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=cmd_reproduce)


def cmd_reproduce(args: argparse.Namespace) -> int:
    # imported here: the experiments and the report are heavy, and every other command (and
    # `groundstation --help`) builds this sub-command's parser
    from groundstation.experiments.plan import Options
    from groundstation.experiments.runner import reproduce, stderr_progress
    from groundstation.report import write_report

    opts = Options(runs=args.runs, quick=args.quick, seed=args.seed, jobs=args.jobs)
    progress = None if args.quiet or opt(args, "json", False) else stderr_progress()
    rep = reproduce(opts, progress)
    if not rep.records:
        raise GroundStationError("no run completed: " + "; ".join(rep.failures[:3]))
    written = write_report(rep, args.out, draw=False if args.no_figures else None)
    summary = {"report": str(written.report), "csv": str(written.csv), "runs": written.rows,
               "figures": [str(f) for f in written.figures], "failures": rep.failures,
               "wall_s": round(rep.wall_s, 1), "device_s": round(rep.device_s, 1)}
    text = (f"wrote {written.report} ({written.rows} runs in {written.csv}, "
            f"{len(written.figures)} figures) in {rep.wall_s:.0f} s")
    if rep.failures:
        text += f"\n{len(rep.failures)} job(s) failed: " + "; ".join(rep.failures)
    emit(args, summary, text)
    if rep.failures:
        sys.stderr.write(f"groundstation: {len(rep.failures)} job(s) failed\n")
        return 1
    return 0
