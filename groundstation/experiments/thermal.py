"""Experiment: long straight runs on a warming board, with and without ``gyro_tc``.

The board warms up after power-on (TemperatureParams) and the gyro's null follows it
(GyroParams.temp_slope_dps_per_c): a ramp of the bias the calibration at the start cannot see.
The firmware can subtract it using the gyro's TEMP pin, read on the ADS1256's second input,
with ``gyro_tc`` set to the null's temperature coefficient. Here ``gyro_tc`` is set to the
model's own slope (an ideal characterisation of the unit; a real one would be measured on the
bench), against 0 (off). Paired: a seed meets the same unit and noise in both.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from groundstation.experiments.plan import Job, Options, RunRecord, straight_task
from groundstation.experiments.stats import Spread, paired_difference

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
    off_heading_deg: Spread
    """True end heading (SIM_TRUTH, signed, CCW +) without compensation: the warm-up's
    systematic part is its mean, the seeds' own errors its spread."""
    on_heading_deg: Spread
    paired_shift_deg: Spread
    """Per seed end heading with compensation minus without: what the compensation removed."""
    duration_s: Spread


def summarise(records: Sequence[RunRecord], opts: Options) -> Summary:
    lat: dict[int, dict[int, float]] = {}
    head: dict[int, dict[int, float]] = {}
    dur: list[float] = []
    for r in records:
        if r.ok and r.lateral_mm():
            tc = int(r.tags["gyro_tc"])
            lat.setdefault(tc, {})[r.seed] = abs(r.lateral_mm()[-1])
            head.setdefault(tc, {})[r.seed] = float(r.truth["heading_change_deg"])
            dur.append(float(r.odometry["duration_s"]))
    off, on = lat.get(0, {}), lat.get(TC_UDPS_K, {})
    h_off, h_on = head.get(0, {}), head.get(TC_UDPS_K, {})
    return Summary(distance(opts), Spread.of(off.values()), Spread.of(on.values()),
                   paired_difference(off, on),
                   Spread.of(h_off.values()), Spread.of(h_on.values()),
                   paired_difference(h_on, h_off), Spread.of(dur))


def warmup_heading_deg(slope_dps_per_c: float, warmup_c: float, tau_s: float,
                       calibrate_s: float, run_s: float) -> float:
    """The first-order model's heading error from the warm-up (deg, CCW +): the null rises by
    slope x warmup x (1 - exp(-t / tau)) after power-on; the calibration (taken as starting at
    power-on) removes its mean over [0, calibrate_s], and the loop, holding the gyro's heading,
    turns the body by minus the integral of the rest over the run that follows."""
    def integral(t0: float, t1: float) -> float:  # of 1 - exp(-t / tau) dt
        return (t1 - t0) + tau_s * (math.exp(-t1 / tau_s) - math.exp(-t0 / tau_s))

    cal = integral(0.0, calibrate_s) / calibrate_s
    rise = integral(calibrate_s, calibrate_s + run_s) - cal * run_s
    return -slope_dps_per_c * warmup_c * rise
