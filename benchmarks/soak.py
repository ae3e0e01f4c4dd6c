"""Lossy-link soak (issue 13.15): does every `run` complete on a line losing 1 % of its bytes?

Each run is the command a user types, end to end in its own processes: ``groundstation
--speedup max --seed N --emulator-args "--fault-drop 0.01 --fault-flip 0.001" run straight
--distance 2 --speed 0.32`` (the embedded emulator drops 1 % of the bytes and flips a bit in
0.1 % of them, both ways). A run completes when it exits 0 and reports COMPLETED. Seeds 1-200
(quick: 1-2, a smoke test of this section; the suite's tests/robustness/test_lossy_soak.py
runs 8), two runs at a time (the machine has two cores).
"""

from __future__ import annotations

import collections
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

from benchmarks.report import Section

FAULTS = "--fault-drop 0.01 --fault-flip 0.001"
RUN_ARGS = ("run", "straight", "--distance", "2", "--speed", "0.32")
SEEDS_FULL = range(1, 201)
SEEDS_QUICK = range(1, 3)
RUN_TIMEOUT_S = 180.0
JOBS = 2


@dataclass
class SoakRun:
    seed: int
    completed: bool
    exit_code: int | None  # None: killed at RUN_TIMEOUT_S
    wall_s: float
    why: str  # the last line of stderr when it did not complete


def _command(seed: int) -> list[str]:
    exe = shutil.which("groundstation", path=str(Path(sys.executable).parent))
    head = [exe] if exe else [sys.executable, "-c",
                              "from groundstation.cli.main import main; raise SystemExit(main())"]
    return [*head, "--speedup", "max", "--seed", str(seed), "--emulator-args", FAULTS, *RUN_ARGS]


def one_run(seed: int, timeout_s: float = RUN_TIMEOUT_S) -> SoakRun:
    """One CLI run against the lossy embedded emulator."""
    start = time.monotonic()
    try:
        proc = subprocess.run(_command(seed), capture_output=True, text=True, timeout=timeout_s,
                              check=False)
    except subprocess.TimeoutExpired:
        return SoakRun(seed, False, None, time.monotonic() - start,
                       f"no exit within {timeout_s:g} s")
    completed = proc.returncode == 0 and ": COMPLETED" in proc.stdout
    lines = [ln for ln in (proc.stderr or proc.stdout).splitlines() if ln.strip()]
    why = "" if completed else (lines[-1] if lines else f"exit {proc.returncode}")
    return SoakRun(seed, completed, proc.returncode, time.monotonic() - start, why[:300])


def soak(seeds: range | list[int], jobs: int = JOBS) -> list[SoakRun]:
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(one_run, seeds))


def run(quick: bool) -> Section:
    seeds = SEEDS_QUICK if quick else SEEDS_FULL
    sec = Section("soak", "Soak: `run straight` through a line losing 1 % of its bytes")
    runs = soak(seeds)
    done = sum(r.completed for r in runs)
    failures = collections.Counter(r.why for r in runs if not r.completed)
    sec.add("completion_rate", f"runs completed, seeds {seeds[0]}-{seeds[-1]}",
            done / len(runs), "fraction",
            f"{done} of {len(runs)}; failures: "
            + ("; ".join(f"{n}x {why}" for why, n in failures.most_common(5)) or "none"),
            target=(">=", 1.0))
    walls = sorted(r.wall_s for r in runs)
    sec.add("run_wall_p50_s", "wall time of one run, p50", walls[len(walls) // 2], "s",
            f"max {walls[-1]:.1f} s, {JOBS} runs at a time")
    sec.notes.append(
        f"Each run: `groundstation --speedup max --seed N --emulator-args \"{FAULTS}\" "
        f"{' '.join(RUN_ARGS)}`, its own ground station and embedded emulator processes. "
        "Completed means exit status 0 and a COMPLETED result line.")
    sec.details["runs"] = [asdict(r) for r in runs]
    return sec
