"""What to run: options, moves, jobs and the records they produce.

A :class:`Job` is one emulator session (one seed, gyro on or off) that drives a sequence of
moves (:class:`MoveTask`). Each move yields one :class:`RunRecord`, one row of ``runs.csv``.
Everything here is plain data, so jobs and records cross process boundaries (``--jobs``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from groundstation.moves import MoveSpec
from protocol.procedures import DEFAULT_CALIBRATION_S

CALIBRATE_S = DEFAULT_CALIBRATION_S
"""Calibration at rest before every gyro move, as the paper's operator did ("after
initialization such as calibration, the robot walks"); the paper gives no duration. The one
default of every client (:mod:`protocol.procedures`, which justifies it)."""


SCALE_TURNS = 2
"""Full turns of the gyro scale calibration (720 deg: a +-10 % unit ends within +-72 deg)."""


def scale_calibration_task(speed_m_s: float) -> MoveTask:
    """The operator's gyro scale calibration as a job's task (``groundstation calibrate scale
    --truth``): the session writes ``gyro_scale`` for the job's later moves."""
    return MoveTask(f"scale calibration, {SCALE_TURNS} turns",
                    MoveSpec("turn", angle_deg=360.0 * SCALE_TURNS, speed_m_s=speed_m_s),
                    tags={"scale_calibration": SCALE_TURNS})


def straight_task(distance_m: float, speed_m_s: float, tags: Mapping[str, Any],
                  note: str = "") -> MoveTask:
    """A straight run as a job's task, labelled with its length, speed and ``note``."""
    return MoveTask(f"straight {distance_m:g} m at {speed_m_s:g} m/s{note}",
                    MoveSpec("straight", distance_m=distance_m, speed_m_s=speed_m_s), tags=tags)


@dataclass(frozen=True)
class Options:
    """The command line's choices: repetitions, reduced sizes, base seed, parallel jobs.

    ``runs`` 20: the verdicts are confidence intervals over the seeds (issue 15 asks for at
    least 20); ``quick`` (the test suite's reduced version) runs one seed, where no interval
    exists and the verdicts say n/a."""

    runs: int = 20
    quick: bool = False
    seed: int = 0
    jobs: int = 2

    def __post_init__(self) -> None:
        if self.runs < 1:
            raise ValueError("runs must be at least 1")
        if self.jobs < 1:
            raise ValueError("jobs must be at least 1")

    @property
    def seeds(self) -> list[int]:
        """Seeds of the repetitions: seed, seed + 1, ... (one emulator unit each)."""
        n = 1 if self.quick else self.runs
        return [self.seed + i for i in range(n)]


@dataclass(frozen=True)
class MoveTask:
    """One move of a job: what to drive, firmware parameters for it (raw values) and tags
    (experiment-specific columns copied to the CSV row)."""

    label: str
    spec: MoveSpec
    params: Mapping[str, int] = field(default_factory=dict)
    tags: Mapping[str, Any] = field(default_factory=dict)

    def expected_device_s(self) -> float:
        """A rough device-time estimate (s) for scheduling the longest jobs first."""
        s = self.spec
        v = max(s.speed_m_s, 1e-3)
        turn_s = math.radians(1.0) * 0.2 / v  # seconds per degree on the spot (b = 0.4 m)
        if s.kind == "straight":
            return abs(s.distance_m) / v + 2.0
        if s.kind == "turn":
            return abs(s.angle_deg) * turn_s + 1.5
        return s.sides * (s.side_m / v + 360.0 / s.sides * turn_s + 3.0)


@dataclass(frozen=True)
class Job:
    """One emulator session: a seed, the gyro on or off, and the moves to drive in order.

    With the gyro on, each move is preceded by a calibration of ``calibrate_s`` at rest.
    ``params`` are raw firmware parameters set (PARAM_SET) at the start of the session.
    """

    experiment: str
    name: str
    seed: int
    gyro: bool
    tasks: tuple[MoveTask, ...]
    params: Mapping[str, int] = field(default_factory=dict)
    calibrate_s: float = CALIBRATE_S
    emulator_args: tuple[str, ...] = ()

    @property
    def key(self) -> str:
        return f"{self.experiment}/{self.name}/seed{self.seed}/{'gyro' if self.gyro else 'enc'}"

    def expected_device_s(self) -> float:
        cal = self.calibrate_s + 0.5 if self.gyro else 0.0
        return sum(t.expected_device_s() + cal for t in self.tasks)


@dataclass
class RunRecord:
    """The outcome of one move: identity, inputs and the measured results.

    ``report`` is :func:`groundstation.moves.run_move`'s report (odometry and SIM_TRUTH
    results); ``control`` the heading-loop statistics from TELEMETRY; ``track`` the true path
    in the move's start frame (x, y in metres, SIM_TRUTH, downsampled); ``link`` what the link
    lost while it ran.
    """

    experiment: str
    job: str
    index: int
    seed: int
    gyro: bool
    label: str
    spec: MoveSpec
    params: dict[str, int]
    tags: dict[str, Any]
    report: dict[str, Any]
    control: dict[str, float] | None
    track: list[tuple[float, float]] | None
    wall_s: float
    link: dict[str, int] = field(default_factory=dict)
    """Frames the link lost during the move (``seq_gaps``, bad frames, ``lost`` their sum) and
    the ``attempts`` its job took."""

    @property
    def ok(self) -> bool:
        return self.report.get("result") == "COMPLETED"

    @property
    def truth(self) -> dict[str, Any]:
        return self.report.get("truth") or {}

    @property
    def odometry(self) -> dict[str, Any]:
        return self.report.get("odometry") or {}

    def lateral_mm(self) -> list[float]:
        """True lateral deviation (mm, left +) at each metre mark of a straight run."""
        return [m["lateral_m"] * 1e3 for m in self.truth.get("lateral_deviation", [])]
