"""Experiment 2: fixed-angle turns of 30 .. 360 deg in 30 deg steps at 0.32 m/s.

Commanded against actual (true, from SIM_TRUTH) turn angle, with and without the gyro; the
paper measured the actual angle with a protractor. One job per seed and gyro setting drives all
angles in turn (counter-clockwise), calibrating before each gyro turn. The gyro job drives them
twice: with the unit as it comes (``gyro_scale`` 1: its sensitivity is off by up to +-10 %,
the datasheet's limits), then, after a scale calibration of ``SCALE_TURNS`` full turns answered
by the emulator's truth, again with the calibrated scale. The encoder-only turns also run at
other effective wheelbases E_b (an assumption with a range, section 2), so the report can show
how the verdict moves across that range.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from groundstation.experiments.plan import (
    Job,
    MoveTask,
    Options,
    RunRecord,
    scale_calibration_task,
)
from groundstation.experiments.stats import Spread, paired_difference
from groundstation.moves import MoveSpec

DEFAULT_EB = 1.01
"""The model's default E_b (RobotParams.wheelbase_ratio; the report checks they agree)."""

NAME = "turns"
TITLE = "Fixed-angle turns"
SPEED_M_S = 0.32
ANGLES_DEG = tuple(range(30, 361, 30))
QUICK_ANGLES_DEG = (90, 360)
WHEELBASE_RATIOS = (1.0, 1.01, 1.02, 1.03)
"""E_b across its documented range (1.01 is the default; the others are extra encoder jobs)."""
QUICK_WHEELBASE_RATIOS = (1.0, 1.01)
SWEEP_ANGLES_DEG = (90, 180, 360)
QUICK_SWEEP_ANGLES_DEG = (360,)


def angles(opts: Options) -> tuple[int, ...]:
    return QUICK_ANGLES_DEG if opts.quick else ANGLES_DEG


def _turns(angle_list: tuple[int, ...], phase: str) -> tuple[MoveTask, ...]:
    return tuple(MoveTask(f"turn {a} deg ({phase})",
                          MoveSpec("turn", angle_deg=a, speed_m_s=SPEED_M_S),
                          tags={"angle_deg": a, "phase": phase}) for a in angle_list)


def plan(opts: Options) -> list[Job]:
    a = angles(opts)
    scale = scale_calibration_task(SPEED_M_S)
    jobs = []
    for seed in opts.seeds:
        jobs.append(Job(NAME, "angles", seed, True,
                        (*_turns(a, "uncalibrated"), scale, *_turns(a, "calibrated"))))
        jobs.append(Job(NAME, "angles", seed, False, _turns(a, "encoders")))
        sweep = QUICK_SWEEP_ANGLES_DEG if opts.quick else SWEEP_ANGLES_DEG
        for eb in QUICK_WHEELBASE_RATIOS if opts.quick else WHEELBASE_RATIOS:
            if eb != DEFAULT_EB:
                jobs.append(Job(NAME, f"eb{eb:g}", seed, False, tuple(
                    MoveTask(t.label, t.spec, tags={**t.tags, "wheelbase_ratio": eb})
                    for t in _turns(sweep, "encoders")),
                    emulator_args=("--wheelbase-ratio", f"{eb:g}")))
    return jobs


@dataclass(frozen=True)
class Row:
    angle_deg: int
    gyro: bool
    actual_deg: Spread
    error_deg: Spread  # actual - commanded
    abs_error_deg: Spread


PHASES = ("uncalibrated", "calibrated", "encoders")


@dataclass(frozen=True)
class Summary:
    rows: list[Row]
    """Per angle and phase (``gyro`` is True for both gyro phases) at the default E_b."""
    phases: dict[tuple[int, str], Row]
    scale_residual: Spread
    """Per seed: calibrated gyro_scale x the unit's true sensitivity ratio - 1 (what the
    calibration left), from the records' gyro_scale and the uncalibrated turns."""
    per_seed_abs: dict[str, dict[int, float]]
    """Per phase (and ``eb<E_b>`` for the sweep): seed -> mean |error| over its angles."""
    eb_sweep: dict[float, Spread]
    """E_b -> per seed, encoder mean |error| minus calibrated-gyro mean |error| over the sweep
    angles (paired by seed; positive: the gyro is better)."""

    def row(self, angle: int, gyro: bool, phase: str | None = None) -> Row:
        key = phase or ("calibrated" if gyro else "encoders")
        return self.phases[(angle, key)]

    def mean_abs_error(self, gyro: bool, phase: str | None = None) -> float:
        key = phase or ("calibrated" if gyro else "encoders")
        vals = [r.abs_error_deg.mean for (a, p), r in self.phases.items()
                if p == key and r.abs_error_deg.n]
        return sum(vals) / len(vals) if vals else float("nan")

    def paired(self, better: str, worse: str) -> Spread:
        """Per seed: mean |error| of ``worse`` minus that of ``better`` (positive: better)."""
        a, b = self.per_seed_abs.get(better, {}), self.per_seed_abs.get(worse, {})
        return paired_difference(b, a)


def _phase_runs(records: Sequence[RunRecord], phase: str, eb: float = 0.0) -> list[RunRecord]:
    return [r for r in records if r.ok and r.tags.get("phase") == phase
            and r.tags.get("wheelbase_ratio", 0.0) == eb and "turn_error_deg" in r.truth]


def _per_seed(runs: Sequence[RunRecord], angle_set: set[int] | None = None) -> dict[int, float]:
    by: dict[int, list[float]] = {}
    for r in runs:
        if angle_set is None or r.tags["angle_deg"] in angle_set:
            by.setdefault(r.seed, []).append(abs(r.truth["turn_error_deg"]))
    return {k: sum(v) / len(v) for k, v in by.items()}


def summarise(records: Sequence[RunRecord], opts: Options) -> Summary:
    phases: dict[tuple[int, str], Row] = {}
    for a in angles(opts):
        for phase in PHASES:
            runs = [r for r in _phase_runs(records, phase) if r.tags.get("angle_deg") == a]
            err = [r.truth["turn_error_deg"] for r in runs]
            phases[(a, phase)] = Row(a, phase != "encoders",
                                     Spread.of(r.truth.get("actual_turn_deg") for r in runs),
                                     Spread.of(err), Spread.of(abs(e) for e in err))
    rows = [phases[(a, p)] for a in angles(opts) for p in ("calibrated", "encoders")]
    per_seed = {p: _per_seed(_phase_runs(records, p)) for p in PHASES}
    sweep = set(QUICK_SWEEP_ANGLES_DEG if opts.quick else SWEEP_ANGLES_DEG)
    gyro_sweep = _per_seed(_phase_runs(records, "calibrated"), sweep)
    eb_sweep = {}
    for eb in QUICK_WHEELBASE_RATIOS if opts.quick else WHEELBASE_RATIOS:
        runs = _phase_runs(records, "encoders", 0.0 if eb == DEFAULT_EB else eb)
        enc = _per_seed(runs, sweep)
        per_seed[f"eb{eb:g}"] = enc
        eb_sweep[eb] = paired_difference(enc, gyro_sweep)
    return Summary(rows, phases, _scale_residual(records), per_seed, eb_sweep)


def _scale_residual(records: Sequence[RunRecord]) -> Spread:
    """The calibrated scale against the unit's truth: the uncalibrated turns measure the unit
    (actual = commanded / ratio), so ratio = commanded / actual over them."""
    out = []
    for r in records:
        if "gyro_scale_ppm" not in r.report:
            continue
        unc = [x for x in _phase_runs(records, "uncalibrated") if x.seed == r.seed]
        if not unc:
            continue
        big = max(unc, key=lambda x: x.tags["angle_deg"])
        ratio = big.tags["angle_deg"] / big.truth["actual_turn_deg"]
        out.append(r.report["gyro_scale_ppm"] / 1e6 * ratio - 1.0)
    return Spread.of(out)


def predicted_relative_error(gyro: bool, scale_factor_error: float, wheelbase_ratio: float
                             ) -> float:
    """(actual - commanded) / commanded that the error model predicts for a turn on the spot.

    The turn stops when the heading the loop uses reaches the target. The gyro reads
    ``(1 + sf)`` times the true rate, so the body turns ``1 / (1 + sf)`` of the angle; the
    encoders' heading is ``(s_R - s_L) / b_nominal``, and the body turns ``(s_R - s_L) /
    b_effective``, i.e. ``1 / E_b`` of the angle. (Plus a tolerance band of +-turn_tolerance and
    the residual gyro bias over the turn's few seconds.)
    """
    return 1.0 / (1.0 + scale_factor_error) - 1.0 if gyro else 1.0 / wheelbase_ratio - 1.0
