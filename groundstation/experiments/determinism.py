"""A self-check: the same job run twice at the same time must give the same results.

Both copies share the CPU with each other (and with anything else on the machine), so their
wall-clock timing differs. Everything the device reports every servo period (TELEMETRY) or once
per move (MOVE_RESULT) must be bit-identical, and so must the true poses at rest (start and
end). The true path comes from SIM_TRUTH, which the device sends every *other* servo period;
which period a move starts in depends on when its command arrived, so the path is sampled at
one of two phases: values interpolated between samples (the metre marks) may differ by the
interpolation error, micrometres, and the sampled track points are not compared (only its end).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from groundstation.experiments import straight, turns
from groundstation.experiments.plan import Job, Options, RunRecord

TRUTH_TOLERANCE = 1e-5
"""Largest difference (m or deg) allowed in values interpolated between SIM_TRUTH samples."""
_SAMPLED = ("report.truth.lateral_deviation",)
MAX_LISTED = 10


@dataclass(frozen=True)
class DeterminismCheck:
    runs: int
    identical: bool
    differences: list[str]
    exact_values: int  # values compared bit for bit
    sampled_values: int  # values compared within TRUTH_TOLERANCE
    max_sampled_difference: float


def check_job(opts: Options) -> Job:
    """A short job that exercises a straight run and a turn with the gyro."""
    quick = Options(runs=1, quick=True, seed=opts.seed, jobs=opts.jobs)
    s = straight.plan(quick)[0]
    t = turns.plan(quick)[0]
    return Job("determinism", "check", opts.seed, True, (s.tasks[-1], t.tasks[0]))


def _leaves(obj: Any, path: str = "") -> Iterator[tuple[str, Any]]:
    if isinstance(obj, dict):
        for k in sorted(obj):
            yield from _leaves(obj[k], f"{path}.{k}" if path else str(k))
    elif isinstance(obj, list | tuple):
        yield (f"{path}#len", len(obj))
        for i, v in enumerate(obj):
            yield from _leaves(v, f"{path}[{i}]")
    else:
        yield path, obj


def _measured(r: RunRecord) -> dict[str, Any]:
    report = {k: v for k, v in r.report.items() if k not in ("wall_time_s",)}
    end = r.track[-1] if r.track else None
    return dict(_leaves({"report": report, "control": r.control, "track_end": end}))


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


def compare(a: list[RunRecord], b: list[RunRecord]) -> DeterminismCheck:
    diffs: list[str] = []
    exact = sampled = 0
    worst = 0.0
    if len(a) != len(b):
        diffs.append(f"{len(a)} records against {len(b)}")
    for x, y in zip(a, b, strict=False):
        mx, my = _measured(x), _measured(y)
        for key in sorted(set(mx) | set(my)):
            va, vb = mx.get(key), my.get(key)
            is_sampled = key.startswith(_SAMPLED) and not key.endswith("#len")
            if is_sampled and isinstance(va, float) and isinstance(vb, float):
                sampled += 1
                worst = max(worst, abs(va - vb))
                if abs(va - vb) > TRUTH_TOLERANCE:
                    diffs.append(f"{x.label}: {key} {va} != {vb}")
            else:
                exact += 1
                if not _same(va, vb):
                    diffs.append(f"{x.label}: {key} {va} != {vb}")
    return DeterminismCheck(len(a), not diffs, diffs[:MAX_LISTED], exact, sampled, worst)
