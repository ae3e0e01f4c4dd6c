"""Writing the report: ``paper.md``, its PNG figures and ``runs.csv`` into one directory."""

from __future__ import annotations

import datetime
from dataclasses import dataclass
from pathlib import Path

from groundstation.experiments.runner import Reproduction
from groundstation.report import figures
from groundstation.report.csvout import write_runs_csv
from groundstation.report.errors import ReportError
from groundstation.report.sections import (
    caltime,
    checks,
    model,
    noise,
    polygons,
    setup,
    straight,
    sweep,
    thermal,
    turns,
    umbmark,
)
from groundstation.report.sections.base import Context

REPORT_NAME = "paper.md"
CSV_NAME = "runs.csv"
SECTIONS = (setup, model, straight, caltime, turns, thermal, polygons, sweep, umbmark, noise,
            checks)

TITLE = """# Reproducing Chen, Bai & Wu through the whole stack

*Kinematics Control of Wheeled Robot Based on Angular Rate Sensors* (D. Chen, F. Bai, L. Wu,
Beihang University): a rate gyro (ADXRS150) sampled every 100 µs by a 24-bit ADC holds a
differential-drive robot straight through an incremental PID with a dead zone; turns and
polygons, closed with eq. 17. This report reruns the paper's experiments on the emulated
module and robot, through the ground station, the serial protocol and a virtual serial port.
"""


@dataclass(frozen=True)
class Written:
    report: Path
    csv: Path
    figures: list[Path]
    rows: int


def write_report(rep: Reproduction, out_dir: Path, *, draw: bool | None = None) -> Written:
    """Write everything; ``draw`` None draws figures when matplotlib is installed."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ReportError(f"{out_dir}: {exc.strerror or exc}") from exc
    ctx = Context(rep, out_dir, figures.available() if draw is None else draw)
    rendered = [section.render(ctx) for section in SECTIONS]
    claims = [c for s in rendered for c in s.claims]
    o = rep.options
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    cmd = (f"groundstation reproduce --out {out_dir} --runs {o.runs} --seed {o.seed} "
           f"--jobs {o.jobs}" + (" --quick" if o.quick else ""))
    head = [TITLE, f"Generated {stamp} by `{cmd}`: {len(rep.records)} runs, every one in "
            f"[`{CSV_NAME}`]({CSV_NAME}).\n",
            "## Results at a glance\n", checks.claims_table(claims), ""]
    if not ctx.draw:
        head.append("> matplotlib is not installed (`pip install -e '.[report]'`): no figures.\n")
    text = "\n".join(head) + "\n" + "\n".join(s.markdown for s in rendered)
    path = out_dir / REPORT_NAME
    try:
        path.write_text(text, encoding="utf-8")
        rows = write_runs_csv(rep.records, out_dir / CSV_NAME)
    except OSError as exc:
        raise ReportError(f"{out_dir}: {exc.strerror or exc}") from exc
    return Written(path, out_dir / CSV_NAME, list(ctx.figures_written), rows)
