"""Experiment 3: a triangle and a square at 0.32 m/s, with and without eq. 17 closure.

The closure gap is the true end pose relative to the true start pose (SIM_TRUTH): its distance
and the heading error after the full 360 deg. Each shape is driven with the gyro and with the
encoders only, each with and without closure, and both ways round (left turns and right turns):
one direction alone can hide a systematic error, when the curvature of the sides cancels the
shortfall of the turns (Borenstein & Feng's reason for a bidirectional test). Every run is its
own emulator session.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from groundstation.experiments.plan import (
    Job,
    MoveTask,
    Options,
    RunRecord,
    scale_calibration_task,
)
from groundstation.experiments.stats import Spread
from groundstation.moves import MoveSpec

NAME = "polygons"
TITLE = "Polygons and eq. 17 closure"
SPEED_M_S = 0.32
SIDE_M = 2.0
QUICK_SIDE_M = 0.5
SHAPES = {3: "triangle", 4: "square"}


def side(opts: Options) -> float:
    return QUICK_SIDE_M if opts.quick else SIDE_M


def plan(opts: Options) -> list[Job]:
    """One fresh emulator session per run: for a seed, closure and plain turns meet the same
    sensor errors and noise (common random numbers), so their difference is the method's.
    A gyro session first calibrates the unit's scale (as an operator would before polygons).

    The reduced version (``--quick``, the test suite's) checks that every variant runs and is
    reported, not the comparison: one session per shape and sensor drives its four runs in
    turn (a gyro run still calibrates before it), 4 sessions where the full plan boots 16."""
    s = side(opts)
    cal = () if opts.quick else (scale_calibration_task(SPEED_M_S),)  # quick: turns does it

    def task(n: int, c: bool, cw: bool) -> MoveTask:
        return MoveTask(f"{SHAPES[n]} {s:g} m {'closure' if c else 'plain'} {_dir(cw)}",
                        MoveSpec("polygon", sides=n, side_m=s, speed_m_s=SPEED_M_S,
                                 closure=c, clockwise=cw),
                        tags={"shape": SHAPES[n], "closure": c, "direction": _dir(cw)})

    if opts.quick:
        return [Job(NAME, f"{SHAPES[n]}-all", seed, gyro,
                    tuple(task(n, c, cw) for c in (True, False) for cw in (False, True)))
                for n in SHAPES for seed in opts.seeds for gyro in (True, False)]
    return [Job(NAME, f"{SHAPES[n]}-{'closure' if c else 'plain'}-{_dir(cw)}", seed, gyro,
                (*(cal if gyro else ()), task(n, c, cw)))
            for n in SHAPES for c in (True, False) for cw in (False, True)
            for seed in opts.seeds for gyro in (True, False)]


def _dir(clockwise: bool) -> str:
    return "cw" if clockwise else "ccw"


@dataclass(frozen=True)
class Variant:
    shape: str
    sides: int
    gyro: bool
    closure: bool
    gap_mm: Spread  # both directions together
    heading_deg: Spread  # true end heading - (+-360 deg)
    abs_heading_deg: Spread
    est_gap_mm: Spread  # the robot's own estimate (MOVE_RESULT odometry end)
    est_abs_heading_deg: Spread  # |MOVE_RESULT heading error|
    gap_by_direction_mm: dict[str, Spread]
    tracks: list[list[tuple[float, float]]]


@dataclass(frozen=True)
class Paired:
    """Closure minus plain turns for the same seed and direction (same sensor errors)."""

    shape: str
    gyro: bool
    gap_mm: Spread
    abs_heading_deg: Spread
    est_abs_heading_deg: Spread


@dataclass(frozen=True)
class Summary:
    side_m: float
    variants: list[Variant]
    paired: list[Paired]

    def pair(self, sides: int, gyro: bool) -> Paired:
        return next(p for p in self.paired if p.shape == SHAPES[sides] and p.gyro == gyro)

    def variant(self, sides: int, gyro: bool, closure: bool) -> Variant:
        return next(v for v in self.variants
                    if v.sides == sides and v.gyro == gyro and v.closure == closure)


def summarise(records: Sequence[RunRecord], opts: Options) -> Summary:
    out = []
    for n, shape in SHAPES.items():
        for gyro in (True, False):
            for closure in (True, False):
                runs = [r for r in records if r.ok and r.gyro == gyro
                        and r.tags.get("shape") == shape and r.tags.get("closure") == closure]
                head = [r.truth.get("closure_heading_error_deg") for r in runs]
                out.append(Variant(
                    shape, n, gyro, closure,
                    Spread.of(r.truth.get("closure_gap_m", float("nan")) * 1e3 for r in runs),
                    Spread.of(head), Spread.of(abs(h) for h in head if h is not None),
                    Spread.of(math.hypot(r.odometry["end"]["x_m"], r.odometry["end"]["y_m"])
                              * 1e3 for r in runs if r.odometry),
                    Spread.of(abs(r.odometry["heading_error_deg"]) for r in runs
                              if r.odometry),
                    {d: Spread.of(r.truth.get("closure_gap_m", float("nan")) * 1e3
                                  for r in runs if r.tags.get("direction") == d)
                     for d in ("ccw", "cw")},
                    [r.track for r in runs if r.track]))
    return Summary(side(opts), out, [_paired(records, shape, g)
                                     for shape in SHAPES.values() for g in (True, False)])


def _paired(records: Sequence[RunRecord], shape: str, gyro: bool) -> Paired:
    runs = {(r.seed, r.tags.get("direction"), r.tags.get("closure")): r for r in records
            if r.ok and r.gyro == gyro and r.tags.get("shape") == shape}
    pairs = [(runs[k], runs[(k[0], k[1], False)]) for k in runs
             if k[2] is True and (k[0], k[1], False) in runs]

    def delta(get: Callable[[RunRecord], float]) -> Spread:
        return Spread.of(get(c) - get(p) for c, p in pairs)

    return Paired(shape, gyro, delta(lambda r: r.truth["closure_gap_m"] * 1e3),
                  delta(lambda r: abs(r.truth["closure_heading_error_deg"])),
                  delta(lambda r: abs(r.odometry["heading_error_deg"])))
