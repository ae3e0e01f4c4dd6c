"""Experiment 1: 10 m straight runs at 0.16, 0.32 and 0.48 m/s, with and without the gyro.

The analogues of the paper's Fig. 7 (encoders only) and Fig. 8 (gyro): the true lateral
deviation from the start line at every metre mark (SIM_TRUTH), averaged over the seeds. Every
run is its own emulator session (boot, calibrate if the gyro is on, drive).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

from groundstation.experiments.plan import Job, Options, RunRecord, straight_task
from groundstation.experiments.stats import Spread, paired_difference, welch

NAME = "straight"
TITLE = "Straight runs (Fig. 7 and Fig. 8)"
SPEEDS_M_S = (0.16, 0.32, 0.48)
DISTANCE_M = 10.0
QUICK_DISTANCE_M = 2.0


def distance(opts: Options) -> float:
    return QUICK_DISTANCE_M if opts.quick else DISTANCE_M


def plan(opts: Options) -> list[Job]:
    """One fresh emulator session per run, so that seed s gives every speed the same
    calibration noise (common random numbers: the speeds are compared at equal luck)."""
    d = distance(opts)
    return [Job(NAME, f"v{v:g}", seed, gyro,
                (straight_task(d, v, {"speed_m_s": v}),))
            for v in SPEEDS_M_S for seed in opts.seeds for gyro in (True, False)]


@dataclass(frozen=True)
class Curve:
    """Lateral deviation at each mark for one speed and gyro setting, over the seeds."""

    gyro: bool
    speed_m_s: float
    marks_m: list[float]
    abs_mm: list[Spread]  # |lateral| at each mark
    signed_mm: list[Spread]  # lateral (left +) at each mark
    final_heading_deg: Spread  # true heading change over the run
    turn_rate_rms_dps: float  # RMS over the runs of (true heading change / run duration)

    @property
    def final_abs(self) -> Spread:
        return self.abs_mm[-1] if self.abs_mm else Spread.of([])


@dataclass(frozen=True)
class Summary:
    distance_m: float
    curves: list[Curve]
    paired_slower_worse: tuple[int, int]
    """(seeds whose gyro runs deviated more the slower they went, at every speed step; seeds
    with all three gyro runs). Same seed, same calibration noise: a paired comparison."""
    paired_ratio: Spread
    """Per seed, |y| at 10 m at the slowest speed over |y| at the fastest (gyro; paired)."""
    unpaired: tuple[Spread, Spread, tuple[float, float]]
    """Independent draws: |y| at the slowest speed over the first half of the seeds, at the
    fastest over the second half (disjoint seeds, so no shared calibration noise), and the 95 %
    CI of the difference of their means (Welch)."""
    encoders_minus_gyro: Spread
    """Per seed at 0.48 m/s: |y| encoders - |y| gyro at the last mark (paired)."""

    def curve(self, gyro: bool, speed: float) -> Curve:
        return next(c for c in self.curves if c.gyro == gyro and c.speed_m_s == speed)


def summarise(records: Sequence[RunRecord], opts: Options) -> Summary:
    curves = []
    for gyro in (True, False):
        for v in SPEEDS_M_S:
            runs = [r for r in records if r.gyro == gyro and r.tags.get("speed_m_s") == v]
            lat = [r.lateral_mm() for r in runs if r.ok]
            n_marks = min((len(x) for x in lat), default=0)
            marks = [float(k + 1) for k in range(n_marks)]
            rates = [r.truth["heading_change_deg"] / r.odometry["duration_s"] for r in runs
                     if r.ok and r.odometry.get("duration_s")]
            curves.append(Curve(
                gyro, v, marks,
                [Spread.of(abs(x[k]) for x in lat) for k in range(n_marks)],
                [Spread.of(x[k] for x in lat) for k in range(n_marks)],
                Spread.of(r.truth.get("heading_change_deg", float("nan")) for r in runs),
                math.sqrt(sum(x * x for x in rates) / len(rates)) if rates else math.nan))
    return Summary(distance(opts), curves, _paired(records), _paired_ratio(records),
                   _unpaired(records), _enc_minus_gyro(records))


def _final_by_seed(records: Sequence[RunRecord], gyro: bool, v: float) -> dict[int, float]:
    return {r.seed: abs(r.lateral_mm()[-1]) for r in records
            if r.gyro == gyro and r.ok and r.lateral_mm() and r.tags.get("speed_m_s") == v}


def _paired_ratio(records: Sequence[RunRecord]) -> Spread:
    slow = _final_by_seed(records, True, SPEEDS_M_S[0])
    fast = _final_by_seed(records, True, SPEEDS_M_S[-1])
    return Spread.of(slow[k] / fast[k] for k in slow if k in fast and fast[k] > 0)


def _unpaired(records: Sequence[RunRecord]) -> tuple[Spread, Spread, tuple[float, float]]:
    slow = _final_by_seed(records, True, SPEEDS_M_S[0])
    fast = _final_by_seed(records, True, SPEEDS_M_S[-1])
    seeds = sorted(set(slow) | set(fast))
    half = len(seeds) // 2
    a = Spread.of(slow[k] for k in seeds[:half] if k in slow)
    b = Spread.of(fast[k] for k in seeds[half:] if k in fast)
    return a, b, welch(a, b)


def _enc_minus_gyro(records: Sequence[RunRecord]) -> Spread:
    g = _final_by_seed(records, True, SPEEDS_M_S[-1])
    e = _final_by_seed(records, False, SPEEDS_M_S[-1])
    return paired_difference(e, g)


def _paired(records: Sequence[RunRecord]) -> tuple[int, int]:
    by_seed: dict[int, dict[float, float]] = {}
    for r in records:
        if r.gyro and r.ok and r.lateral_mm():
            by_seed.setdefault(r.seed, {})[r.tags["speed_m_s"]] = abs(r.lateral_mm()[-1])
    full = [d for d in by_seed.values() if len(d) == len(SPEEDS_M_S)]
    worse = sum(all(d[a] > d[b] for a, b in itertools.pairwise(SPEEDS_M_S)) for d in full)
    return worse, len(full)


@dataclass(frozen=True)
class Expectation:
    """What the error model predicts for a straight run (first order, ramps ignored)."""

    speed_m_s: float
    gyro_bias_part_mm: float  # std of the lateral offset from the residual calibration bias
    gyro_noise_part_mm: float  # std from the angle random walk during the run
    gyro_mean_abs_mm: float  # E|y| of the sum (Gaussian: sqrt(2/pi) sigma)
    encoders_mm: float  # encoder-only offset from unequal wheel diameters (deterministic)


def expectations(distance_m: float, calibrate_s: float, noise_density_dps_rt_hz: float,
                 diameter_ratio: float, wheelbase_m: float) -> list[Expectation]:
    """The mechanisms behind Fig. 7 and Fig. 8 in numbers.

    With the gyro the loop holds the *gyro's* heading, so the true heading is minus the gyro's
    accumulated error: a residual bias b left by the calibration (the mean of white noise over
    ``calibrate_s``: std ``N / sqrt(2 T)`` for one-sided density N) plus the angle random walk
    during the run (variance ``N^2 t / 2``). Over t = L / v the lateral offset
    ``y = v * integral(theta dt)`` has variance ``v^2 (sigma_b^2 t^4 / 4 + N^2 t^3 / 6)``: at a
    fixed distance the bias part grows as 1 / v and the noise part as 1 / sqrt(v) - the
    slower the run, the longer the bias integrates, the larger the error. Without the gyro the
    encoder loop keeps the wheel *counts* equal, so unequal diameters curve the path by
    ``kappa = (E_d - 1) / b``: ``y = (1 - cos(kappa L)) / kappa``, the same at every speed.
    """
    n = math.radians(noise_density_dps_rt_hz)
    sigma_b = n / math.sqrt(2.0 * calibrate_s)
    kappa = (diameter_ratio - 1.0) / wheelbase_m
    enc = (1.0 - math.cos(kappa * distance_m)) / kappa if kappa else 0.0
    out = []
    for v in SPEEDS_M_S:
        t = distance_m / v
        bias = v * sigma_b * t * t / 2.0
        noise = v * n * math.sqrt(t**3 / 6.0)
        out.append(Expectation(v, bias * 1e3, noise * 1e3,
                               math.sqrt(2.0 / math.pi) * math.hypot(bias, noise) * 1e3,
                               enc * 1e3))
    return out
