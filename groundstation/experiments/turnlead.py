"""Experiment: the turn's feed-forward lead when the plant's motors differ from its value.

``turn_lead`` (64 ms by default) leads the turn's feed-forward by the lag the firmware assumes
of its wheels; it was a constant taken from the emulator's own motor model. Here the emulated
motor controller's time constant is 30, 60 and 90 ms (60 ms -50 %, as modelled, +50 %), and each
gyro turn runs with the default lead and with a lead matched to the plant (tau + 4 ms of
command frame). After a scale calibration, so the turn error is the loop's, not the unit's.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from groundstation.experiments.plan import Job, MoveTask, Options, RunRecord, scale_calibration_task
from groundstation.experiments.stats import Spread
from groundstation.moves import MoveSpec

NAME = "turnlead"
TITLE = "Turn feed-forward lead against the motor time constant"
SPEED_M_S = 0.32
ANGLE_DEG = 360
QUICK_ANGLE_DEG = 90
MOTOR_TAU_MS = (30, 60, 90)
QUICK_MOTOR_TAU_MS = (30, 90)
FRAME_MS = 4
"""The 8-byte command frame at 19200 baud, 4.2 ms (MotorParams), added to tau for a matched
lead."""
DEFAULT_LEAD_MS = 64


def angle(opts: Options) -> int:
    return QUICK_ANGLE_DEG if opts.quick else ANGLE_DEG


def plan(opts: Options) -> list[Job]:
    a = angle(opts)
    jobs = []
    for tau in QUICK_MOTOR_TAU_MS if opts.quick else MOTOR_TAU_MS:
        leads = sorted({DEFAULT_LEAD_MS, tau + FRAME_MS})
        tasks = [] if opts.quick else [scale_calibration_task(SPEED_M_S)]
        tasks += [MoveTask(f"turn {a} deg, lead {lead} ms, motor tau {tau} ms",
                           MoveSpec("turn", angle_deg=a, speed_m_s=SPEED_M_S),
                           params={"turn_lead": lead},
                           tags={"motor_tau_ms": tau, "turn_lead_ms": lead})
                  for lead in leads]
        jobs += [Job(NAME, f"tau{tau}", seed, True, tuple(tasks),
                     emulator_args=("--motor-tau-ms", str(tau)))
                 for seed in opts.seeds]
    return jobs


@dataclass(frozen=True)
class Point:
    motor_tau_ms: int
    lead_ms: int
    error_deg: Spread
    abs_error_deg: Spread
    duration_s: Spread


@dataclass(frozen=True)
class Summary:
    angle_deg: int
    points: list[Point]


def summarise(records: Sequence[RunRecord], opts: Options) -> Summary:
    keys = sorted({(int(r.tags["motor_tau_ms"]), int(r.tags["turn_lead_ms"])) for r in records
                   if "turn_lead_ms" in r.tags})
    points = []
    for tau, lead in keys:
        runs = [r for r in records if r.ok and r.tags.get("motor_tau_ms") == tau
                and r.tags.get("turn_lead_ms") == lead and "turn_error_deg" in r.truth]
        err = [r.truth["turn_error_deg"] for r in runs]
        points.append(Point(tau, lead, Spread.of(err), Spread.of(abs(e) for e in err),
                            Spread.of(r.odometry.get("duration_s") for r in runs)))
    return Summary(angle(opts), points)
