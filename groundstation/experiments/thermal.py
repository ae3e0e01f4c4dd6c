"""Experiment: long straight runs on a warming board, with and without ``gyro_tc``.

The board warms up after power-on (TemperatureParams) and the gyro's null follows it
(GyroParams.temp_slope_dps_per_c): a ramp of the bias the calibration at the start cannot see.
The firmware can subtract it using the gyro's TEMP pin, read on the ADS1256's second input,
with ``gyro_tc`` set to the null's temperature coefficient. Here ``gyro_tc`` is set to the
model's own slope (an ideal characterisation of the unit; a real one would be measured on the
bench), against 0 (off). Paired: a seed meets the same unit and noise in both.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from groundstation.experiments.plan import Job, Options, RunRecord, straight_task
from groundstation.experiments.stats import Spread

NAME = "thermal"
TITLE = "Temperature compensation on long runs"
SPEED_M_S = 0.32
DISTANCE_M = 30.0
QUICK_DISTANCE_M = 2.0
TC_UDPS_K = 10_000
"""gyro_tc for the compensated runs: GyroParams.temp_slope_dps_per_c (0.01 deg/s/K) in
micro-deg/s per K (the report checks they agree)."""


def distance(opts: Options) -> float:
    return QUICK_DISTANCE_M if opts.quick else DISTANCE_M


def plan(opts: Options) -> list[Job]:
    d = distance(opts)
    return [Job(NAME, f"tc{tc}", seed, True,
                (straight_task(d, SPEED_M_S, {"gyro_tc": tc}, f", gyro_tc {tc}"),),
                params={"gyro_tc": tc})
            for tc in (0, TC_UDPS_K) for seed in opts.seeds]


@dataclass(frozen=True)
class Summary:
    distance_m: float
    off_mm: Spread
    on_mm: Spread
    paired_gain_mm: Spread
    """Per seed |y| without compensation minus |y| with it (positive: it helped)."""


def summarise(records: Sequence[RunRecord], opts: Options) -> Summary:
    by: dict[int, dict[int, float]] = {}
    for r in records:
        if r.ok and r.lateral_mm():
            by.setdefault(int(r.tags["gyro_tc"]), {})[r.seed] = abs(r.lateral_mm()[-1])
    off, on = by.get(0, {}), by.get(TC_UDPS_K, {})
    return Summary(distance(opts), Spread.of(off.values()), Spread.of(on.values()),
                   Spread.of(off[k] - on[k] for k in off if k in on))
