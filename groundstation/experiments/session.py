"""Running one job through the whole stack: ground station, protocol, emulator on a pty.

:func:`execute_job` opens the embedded emulator (``firmware-emulator`` on a virtual serial pair,
``--speedup max`` with lockstep), sets the job's parameters with PARAM_SET, and for each move
calibrates at rest (gyro on), drives it with :func:`groundstation.moves.run_move` and keeps the
TELEMETRY and SIM_TRUTH frames the link recorded while it ran. It is a top-level function so a
process pool can run two jobs (two emulators) at once.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from groundstation import analysis
from groundstation.errors import GroundStationError
from groundstation.experiments.control import control_stats
from groundstation.experiments.errors import JobFailed
from groundstation.experiments.plan import Job, MoveTask, RunRecord
from groundstation.link import Link, open_link
from groundstation.moves import (
    calibrate,
    calibrate_scale,
    read_param,
    run_move,
    truth_end_error,
    wait_status,
)
from protocol import MoveState, u32

SPEEDUP = "max"
"""As fast as the CPU allows; the emulator paces itself on the host's heartbeats (lockstep)."""
SETTLE_MS = 1500
"""Device time to wait after each move before the next command. A move ends "at rest" by the
firmware's measure (no encoder count for a few periods), but the motors' speed decays
geometrically (tau 60 ms) and locks at exactly zero only some 0.8 s after the last command; a
late encoder count in that tail makes the device briefly busy again, and a command sent then
would be refused (REJECTED_BUSY) or start from a state that depends on when, in wall-clock
time, the host reacted. Waiting a fixed device time puts every command on an exactly resting
plant, so each run depends only on its seed and the command sequence."""
TRACK_POINTS = 400
_LOSS_COUNTERS = ("seq_gaps", "crc_errors", "framing_errors", "length_errors")
_MOVING_STATES = (MoveState.STRAIGHT, MoveState.TURN, MoveState.POLYGON, MoveState.STOPPING)


MAX_ATTEMPTS = 3
"""A job whose link lost frames is run again from a fresh boot, at most this many times."""


def execute_job(job: Job) -> list[RunRecord]:
    """Run every move of ``job`` in one emulator session; one record per move.

    The emulator waits for its host (lockstep), but a host starved of CPU for more than 1 s
    of wall time counts as gone (SPEC section 7) and the emulator may then drop frames it cannot
    deliver. The results are deterministic only over a complete link, so a job that lost any
    frame (a sequence gap, a bad frame) is repeated from a fresh boot; each record says how
    many attempts its job took and what the link lost on the last one.
    """
    records: list[RunRecord] = []
    for attempt in range(1, MAX_ATTEMPTS + 1):
        records = _attempt(job)
        for r in records:
            r.link["attempts"] = attempt
        if not any(r.link["lost"] for r in records):
            break
    return records


def _attempt(job: Job) -> list[RunRecord]:
    args = list(job.emulator_args)
    where = "opening the link"
    try:
        with open_link(None, speedup=SPEEDUP, seed=job.seed, emulator_args=args) as link:
            wait_status(link)
            _set_params(link, job.params)
            records = []
            for i, task in enumerate(job.tasks):
                where = f"move {i} ({task.label})"
                try:
                    records.append(_run_task(link, job, i, task))
                except (GroundStationError, TimeoutError) as exc:
                    raise JobFailed(job.key, f"{where}: {type(exc).__name__}: {exc} "
                                    f"[{_device_now(link)}]") from exc
            return records
    except JobFailed:
        raise
    except (GroundStationError, TimeoutError, OSError) as exc:
        raise JobFailed(job.key, f"{where}: {type(exc).__name__}: {exc}") from exc


def _device_now(link: Link) -> str:
    """What the device last reported, to explain a refusal."""
    last = link.store.telemetry.last()
    state = link.store.state
    text = f"device time {link.device_time_ms} ms, state {state}, flags {link.store.flags:#x}"
    if last is not None:
        text += (f", wheels cmd {int(last['cmd_left_mm_s'])}/{int(last['cmd_right_mm_s'])} "
                 f"meas {int(last['meas_left_mm_s'])}/{int(last['meas_right_mm_s'])} mm/s")
    return text


def _set_params(link: Link, params: dict[str, int] | Any) -> None:
    for name, raw in params.items():
        if read_param(link, name) != raw:
            result = link.param_set_raw(name, int(raw)).wait(10)
            if not result.ok:
                raise JobFailed(link.port, f"PARAM_SET {name}={raw}: {result.result.name}")


def _settle(link: Link) -> None:
    """Let SETTLE_MS of device time pass (heartbeats keep the emulator's clock going)."""
    now = link.device_time_ms
    if now is not None and not link.wait_device_time(u32(now + SETTLE_MS), 30.0):
        raise JobFailed(link.port, "the device clock stopped")


def _scale_task(link: Link, job: Job, index: int, task: MoveTask) -> RunRecord:
    """The gyro scale calibration (``groundstation calibrate scale --truth``): its turns, the
    true end heading error from SIM_TRUTH, gyro_scale written for the job's later moves."""
    t0 = time.monotonic()
    data = calibrate_scale(link, int(task.tags["scale_calibration"]), task.spec.speed_m_s,
                           truth_end_error, calibrate_s=job.calibrate_s)
    wall = time.monotonic() - t0
    _settle(link)
    return RunRecord(
        experiment=job.experiment, job=job.key, index=index, seed=job.seed, gyro=job.gyro,
        label=task.label, spec=task.spec, params={**job.params, **task.params},
        tags=dict(task.tags), report={"result": "COMPLETED", **data}, control=None,
        track=None, wall_s=wall, link={"lost": 0})


def _run_task(link: Link, job: Job, index: int, task: MoveTask) -> RunRecord:
    _set_params(link, {**job.params, **task.params})
    if "scale_calibration" in task.tags:
        return _scale_task(link, job, index, task)
    if job.gyro:
        calibrate(link, job.calibrate_s)  # every run starts from a fresh null, as in the paper
    store = link.store
    tele_cursor = store.telemetry.total
    truth_cursor = store.truth.total
    rx0 = link.stats.rx.as_dict()
    t0 = time.monotonic()
    report = run_move(link, task.spec, gyro=job.gyro, calibrate_s=job.calibrate_s)
    wall = time.monotonic() - t0
    _settle(link)
    tele, _ = store.telemetry.since(tele_cursor)
    tele = tele[np.isin(tele["state"], _MOVING_STATES)]
    truth_rows, _ = store.truth.since(truth_cursor)
    report = _truth_at_rest(report, task, truth_rows)
    rx1 = link.stats.rx.as_dict()
    delta = {k: rx1[k] - rx0[k] for k in _LOSS_COUNTERS}
    distance = abs(float((report.get("odometry") or {}).get("distance_m", 0.0)))
    return RunRecord(
        experiment=job.experiment, job=job.key, index=index, seed=job.seed, gyro=job.gyro,
        label=task.label, spec=task.spec, params={**job.params, **task.params},
        tags=dict(task.tags), report=_slim(report),
        control=control_stats(tele, distance) if tele.size else None,
        track=_track(truth_rows, report), wall_s=wall,
        link={**delta, "lost": sum(delta.values())})


def _truth_at_rest(report: dict[str, Any], task: MoveTask, rows: np.ndarray) -> dict[str, Any]:
    """The true results again, ending at the plant's exact rest after the settle time.

    ``run_move`` ends its truth at the first SIM_TRUTH after the final ACK, when the motors may
    still coast by a few hundredths of a degree; which frame that is depends on when the host
    read it. After :func:`_settle` the last frame is the resting pose, whatever the timing."""
    truth = report.get("truth")
    if truth is None or rows.size == 0:
        return report
    s = truth["start"]
    start = analysis.Pose2D(s["x_m"], s["y_m"], s["theta_deg"])
    spec = task.spec
    truth = spec.report(rows, start, None)["truth"]
    if spec.kind == "straight":
        truth["lateral_deviation"] = _last_mark(truth, spec.distance_m)
    return {**report, "truth": truth}


MARK_SLACK_M = 0.02
"""A run that stopped this close short of its last metre mark is measured at its end point."""


def _last_mark(truth: dict[str, Any], distance_m: float) -> list[dict[str, float]]:
    """The metre marks, plus the last one when the robot stopped a hair short of it (its true
    path is a little shorter than the odometry's), measured where the robot came to rest."""
    marks = list(truth["lateral_deviation"])
    last = float(math.floor(abs(distance_m) + 1e-9))
    reached = marks[-1]["mark_m"] if marks else 0.0
    along = abs(truth["final_along_m"])
    if reached < last and along >= last - MARK_SLACK_M:
        marks.append({"mark_m": last, "lateral_m": truth["final_lateral_m"]})
    return marks


def _slim(report: dict[str, Any]) -> dict[str, Any]:
    """The report without what does not pickle cheaply or belong in a record."""
    return {k: v for k, v in report.items() if k not in ("recording",)}


def _track(rows: np.ndarray, report: dict[str, Any]) -> list[tuple[float, float]] | None:
    """True positions in the move's start frame, downsampled to about TRACK_POINTS."""
    truth = report.get("truth")
    if truth is None or rows.size == 0:
        return None
    start = truth["start"]
    pose = analysis.Pose2D(start["x_m"], start["y_m"], start["theta_deg"])
    along, lateral = analysis.in_frame(rows, pose)
    # the frames at rest before and after the move repeat one pose; how many there are depends
    # on when the host read them, so keep one of each run of identical positions
    keep = np.ones(len(along), dtype=bool)
    keep[1:] = (np.diff(along) != 0.0) | (np.diff(lateral) != 0.0)
    along, lateral = along[keep], lateral[keep]
    step = max(1, -(-len(along) // TRACK_POINTS))
    idx = list(range(0, len(along), step))
    if idx[-1] != len(along) - 1:
        idx.append(len(along) - 1)
    return [(round(float(along[i]), 5), round(float(lateral[i]), 5)) for i in idx]
