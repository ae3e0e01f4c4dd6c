"""Experiment: the headline straight run against the calibration time (issue 15 item 5).

10 m at 0.48 m/s with the gyro after calibrations of 1, 2, 5, 10 and 30 s at rest. The paper
gives no calibration time, and the residual null error the calibration leaves (std
``N / sqrt(2 T)``) decides the deviation, so the report shows the whole curve and where the
default (:data:`protocol.procedures.DEFAULT_CALIBRATION_S`) sits on it. Every run is its own
boot; a seed meets the same unit at every calibration time (paired).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from groundstation.experiments.plan import Job, Options, RunRecord, straight_task
from groundstation.experiments.stats import Spread

NAME = "caltime"
TITLE = "Deviation against the calibration time"
SPEED_M_S = 0.48
DISTANCE_M = 10.0
QUICK_DISTANCE_M = 2.0
CALIBRATION_S = (1.0, 2.0, 5.0, 10.0, 30.0)
QUICK_CALIBRATION_S = (1.0, 2.0)


def distance(opts: Options) -> float:
    return QUICK_DISTANCE_M if opts.quick else DISTANCE_M


def times(opts: Options) -> tuple[float, ...]:
    return QUICK_CALIBRATION_S if opts.quick else CALIBRATION_S


def plan(opts: Options) -> list[Job]:
    d = distance(opts)
    return [Job(NAME, f"cal{t:g}", seed, True,
                (straight_task(d, SPEED_M_S, {"calibrate_s": t}, f" after {t:g} s"),),
                calibrate_s=t)
            for t in times(opts) for seed in opts.seeds]


@dataclass(frozen=True)
class Point:
    calibrate_s: float
    final_abs_mm: Spread
    turn_rate_dps: Spread
    """|true heading change| / duration: the residual bias the run integrated."""


@dataclass(frozen=True)
class Summary:
    distance_m: float
    points: list[Point]

    def point(self, t: float) -> Point:
        return next(p for p in self.points if p.calibrate_s == t)


def summarise(records: Sequence[RunRecord], opts: Options) -> Summary:
    points = []
    for t in times(opts):
        runs = [r for r in records if r.ok and r.tags.get("calibrate_s") == t and r.lateral_mm()]
        points.append(Point(
            t, Spread.of(abs(r.lateral_mm()[-1]) for r in runs),
            Spread.of(abs(r.truth["heading_change_deg"]) / r.odometry["duration_s"]
                      for r in runs if r.odometry.get("duration_s"))))
    return Summary(distance(opts), points)
