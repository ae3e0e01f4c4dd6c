"""Evaluating moves: odometry results and, on an emulator, ground truth (SIM_TRUTH).

Pure functions over the store's numpy rows, so the CLI, the UI and notebooks share them. The
lateral deviation follows the paper's method: mark the floor every metre along the intended
line and measure how far the robot is beside it. Here the intended line starts at the true pose
at the start of the move and runs along its true heading; the deviation at mark m is the
lateral offset interpolated where the along-track distance reaches m metres. Positive lateral
is to the left (REP-103).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from protocol import MoveResult, ResultCode

_MDEG = 1e-3  # deg per mdeg


@dataclass(frozen=True)
class Pose2D:
    """x, y in metres, theta in degrees (unwrapped, CCW positive)."""

    x: float
    y: float
    theta_deg: float

    def as_dict(self) -> dict[str, float]:
        return {"x_m": self.x, "y_m": self.y, "theta_deg": self.theta_deg}


def truth_pose(row: np.void | np.ndarray) -> Pose2D:
    """The pose in one SIM_TRUTH row (x_um, y_um, theta_mdeg)."""
    return Pose2D(float(row["x_um"]) / 1e6, float(row["y_um"]) / 1e6,
                  float(row["theta_mdeg"]) * _MDEG)


def in_frame(rows: np.ndarray, start: Pose2D) -> tuple[np.ndarray, np.ndarray]:
    """Along-track and lateral offsets (m) of truth rows in the frame of ``start``."""
    th = math.radians(start.theta_deg)
    dx = rows["x_um"].astype(np.float64) / 1e6 - start.x
    dy = rows["y_um"].astype(np.float64) / 1e6 - start.y
    c, s = math.cos(th), math.sin(th)
    return c * dx + s * dy, -s * dx + c * dy


def lateral_at_marks(rows: np.ndarray, start: Pose2D, distance_m: float,
                     step_m: float = 1.0) -> list[dict[str, float]]:
    """Lateral deviation (m, left positive) at each ``step_m`` mark of along-track distance.

    ``distance_m`` < 0 (driving backwards) measures along the negative x axis of the start
    frame. Marks the robot never reached are left out.
    """
    if rows.size == 0:
        return []
    along, lateral = in_frame(rows, start)
    sign = -1.0 if distance_m < 0 else 1.0
    along = np.maximum.accumulate(along * sign)  # monotone for interpolation
    out = []
    n = math.floor(abs(distance_m) / step_m + 1e-9)
    for k in range(1, n + 1):
        mark = k * step_m
        if mark > along[-1]:
            break
        i = int(np.searchsorted(along, mark))
        if i == 0:
            lat = float(lateral[0])
        else:
            a0, a1 = along[i - 1], along[i]
            w = 0.0 if a1 == a0 else (mark - a0) / (a1 - a0)
            lat = float(lateral[i - 1] + w * (lateral[i] - lateral[i - 1]))
        out.append({"mark_m": round(mark, 6), "lateral_m": lat})
    return out


def odometry_summary(mr: MoveResult | None) -> dict[str, Any] | None:
    if mr is None:
        return None
    return {"result": ResultCode(mr.result).name, "duration_s": mr.duration_ms / 1e3,
            "distance_m": mr.distance_mm / 1e3, "yaw_change_deg": mr.yaw_mdeg * _MDEG,
            "heading_error_deg": mr.heading_error_mdeg * _MDEG,
            "end": {"x_m": mr.x_mm / 1e3, "y_m": mr.y_mm / 1e3,
                    "theta_deg": mr.theta_mdeg * _MDEG},
            "segments_done": mr.segments_done}


@dataclass(frozen=True)
class TruthSummary:
    start: Pose2D
    end: Pose2D
    end_in_start_frame: Pose2D  # x along the start heading, y to its left
    heading_change_deg: float

    def as_dict(self) -> dict[str, Any]:
        return {"start": self.start.as_dict(), "end": self.end.as_dict(),
                "end_in_start_frame": self.end_in_start_frame.as_dict(),
                "heading_change_deg": self.heading_change_deg}


def truth_summary(rows: np.ndarray, start: Pose2D) -> TruthSummary | None:
    if rows.size == 0:
        return None
    end = truth_pose(rows[-1])
    along, lateral = in_frame(rows[-1:], start)
    change = end.theta_deg - start.theta_deg
    return TruthSummary(start, end, Pose2D(float(along[0]), float(lateral[0]), change), change)


def straight_report(distance_m: float, rows: np.ndarray | None, start: Pose2D | None,
                    mr: MoveResult | None) -> dict[str, Any]:
    report: dict[str, Any] = {"odometry": odometry_summary(mr)}
    if rows is not None and start is not None and rows.size:
        ts = truth_summary(rows, start)
        assert ts is not None
        marks = lateral_at_marks(rows, start, distance_m)
        report["truth"] = {**ts.as_dict(), "lateral_deviation": marks,
                           "final_lateral_m": ts.end_in_start_frame.y,
                           "final_along_m": ts.end_in_start_frame.x}
    return report


def turn_report(angle_deg: float, rows: np.ndarray | None, start: Pose2D | None,
                mr: MoveResult | None) -> dict[str, Any]:
    report: dict[str, Any] = {"odometry": odometry_summary(mr), "commanded_deg": angle_deg}
    if mr is not None:
        report["odometry_turn_deg"] = mr.yaw_mdeg * _MDEG
    if rows is not None and start is not None and rows.size:
        ts = truth_summary(rows, start)
        assert ts is not None
        report["truth"] = {**ts.as_dict(), "actual_turn_deg": ts.heading_change_deg,
                           "turn_error_deg": ts.heading_change_deg - angle_deg}
    return report


def polygon_report(sides: int, side_m: float, clockwise: bool, rows: np.ndarray | None,
                   start: Pose2D | None, mr: MoveResult | None) -> dict[str, Any]:
    report: dict[str, Any] = {"odometry": odometry_summary(mr)}
    if mr is not None:
        report["odometry_closure_gap_m"] = math.hypot(mr.x_mm, mr.y_mm) / 1e3
    if rows is not None and start is not None and rows.size:
        ts = truth_summary(rows, start)
        assert ts is not None
        total = -360.0 if clockwise else 360.0
        gap = ts.end_in_start_frame
        report["truth"] = {**ts.as_dict(),
                           "closure_gap_m": math.hypot(gap.x, gap.y),
                           "closure_heading_error_deg": ts.heading_change_deg - total}
    return report
