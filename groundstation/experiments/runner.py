"""Running every experiment's jobs, two emulator sessions at a time, and summarising them.

Jobs are independent emulator sessions, so they run in a process pool (``--jobs``, default 2
for 2 cores; each job is itself two processes: this side and the emulator). The longest jobs go
first so the pool finishes together. A failed job is reported and the others go on; their
records still make a report.
"""

from __future__ import annotations

import faulthandler
import multiprocessing
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from types import ModuleType
from typing import Any, TextIO

from groundstation.experiments import EXPERIMENTS, caltime, determinism
from groundstation.experiments.errors import ExperimentError
from groundstation.experiments.plan import CALIBRATE_S, Job, Options, RunRecord
from groundstation.experiments.session import execute_job

ProgressFn = Callable[[str], None]


@dataclass
class Reproduction:
    """Everything a report needs: the options, every record, the summaries and the timing."""

    options: Options
    records: list[RunRecord]
    summaries: dict[str, Any]
    failures: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    jobs: int = 0
    determinism: determinism.DeterminismCheck | None = None

    def records_of(self, name: str) -> list[RunRecord]:
        return [r for r in self.records if r.experiment == name]

    @property
    def device_s(self) -> float:
        """Simulated time the moves took, summed over every run."""
        return sum(float(r.odometry.get("duration_s", 0.0)) for r in self.records)


QUICK_CALIBRATE_S = 1.0
"""The reduced version (``--quick``, the test suite's) calibrates 1 s instead of the default:
it checks that everything runs, not the numbers (the calibration-time experiment keeps its
own times)."""


def plan_all(opts: Options, experiments: Iterable[ModuleType] = EXPERIMENTS) -> list[Job]:
    jobs = [job for exp in experiments for job in exp.plan(opts)]
    if opts.quick:
        jobs = [replace(j, calibrate_s=QUICK_CALIBRATE_S)
                if j.calibrate_s == CALIBRATE_S and j.experiment != caltime.NAME else j
                for j in jobs]
    return sorted(jobs, key=lambda j: -j.expected_device_s())  # longest first


def run_jobs(jobs: Sequence[Job], workers: int, progress: ProgressFn | None = None
             ) -> tuple[list[RunRecord], list[str]]:
    """Run ``jobs`` on ``workers`` processes (in this process when 1); records and failures."""
    records: list[RunRecord] = []
    failures: list[str] = []
    done = 0

    def note(job: Job, text: str) -> None:
        if progress is not None:
            progress(f"[{done}/{len(jobs)}] {job.key}: {text}")

    if workers <= 1:
        for job in jobs:
            try:
                records += execute_job(job)
                done += 1
                note(job, "done")
            except ExperimentError as exc:
                done += 1
                failures.append(str(exc))
                note(job, f"FAILED ({exc})")
        return records, failures
    # spawn: each worker starts clean (no inherited link threads or file descriptors)
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                             initializer=faulthandler.enable) as pool:
        futures: dict[Future[list[RunRecord]], Job] = {pool.submit(execute_job, j): j
                                                       for j in jobs}
        for fut in as_completed(futures):
            job = futures[fut]
            done += 1
            try:
                records += fut.result()
                note(job, "done")
            except Exception as exc:  # a worker's error arrives re-raised here
                failures.append(f"{job.key}: {exc}")
                note(job, f"FAILED ({exc})")
    return records, failures


def reproduce(opts: Options, progress: ProgressFn | None = None,
              experiments: Sequence[ModuleType] = EXPERIMENTS,
              check_determinism: bool = True) -> Reproduction:
    """Plan, run and summarise every experiment; then run one short job twice at once and
    compare (:mod:`.determinism`)."""
    t0 = time.monotonic()
    jobs = plan_all(opts, experiments)
    records, failures = run_jobs(jobs, opts.jobs, progress)
    order = {job.key: i for i, job in enumerate(jobs)}
    records.sort(key=lambda r: ([e.NAME for e in experiments].index(r.experiment), r.seed,
                                not r.gyro, order.get(r.job, 0), r.index))
    summaries = {exp.NAME: exp.summarise([r for r in records if r.experiment == exp.NAME], opts)
                 for exp in experiments}
    check = None
    if check_determinism:
        job = determinism.check_job(opts)
        twins, errors = run_jobs([job, job], min(2, opts.jobs), progress)
        failures += errors
        if not errors:  # each job's records arrive together
            n = len(job.tasks)
            check = determinism.compare(twins[:n], twins[n:])
    return Reproduction(opts, records, summaries, failures, time.monotonic() - t0, len(jobs),
                        check)


def stderr_progress(stream: TextIO | None = None) -> ProgressFn:
    out = stream or sys.stderr

    def show(text: str) -> None:
        out.write(text + "\n")
        out.flush()

    return show
