"""``runs.csv``: one row per run with the experiment, seed, parameters and results.

Columns are the union over all runs in a fixed order; a cell is empty where a quantity does not
apply (a turn has no lateral deviation). Lengths in mm, angles in degrees, times in seconds.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from groundstation.experiments.plan import RunRecord
from groundstation.experiments.umbmark import end_error_mm

IDENTITY = ("experiment", "job", "index", "seed", "gyro", "label")
SPEC = {"straight": ("distance_m", "speed_m_s"), "turn": ("angle_deg", "speed_m_s"),
        "polygon": ("sides", "side_m", "speed_m_s", "closure", "clockwise")}
MAX_MARKS = 10


def _r(v: Any, digits: int = 3) -> Any:
    if isinstance(v, float):
        return "" if math.isnan(v) else round(v, digits)
    return v


def flatten(r: RunRecord) -> dict[str, Any]:
    """The CSV row of one run."""
    row: dict[str, Any] = {"experiment": r.experiment, "job": r.job, "index": r.index,
                           "seed": r.seed, "gyro": int(r.gyro), "label": r.label,
                           "kind": r.spec.kind}
    for name in SPEC.get(r.spec.kind, ()):
        v = getattr(r.spec, name)
        row[name] = int(v) if isinstance(v, bool) else v
    for name, raw in sorted(r.params.items()):
        row[f"param_{name}"] = raw
    for name, value in r.tags.items():
        if name not in row and name not in r.params:
            row[f"tag_{name}"] = int(value) if isinstance(value, bool) else value
    rep = r.report
    odo = r.odometry
    row.update({"result": rep.get("result"), "sends": rep.get("sends"),
                "device_s": odo.get("duration_s"), "wall_s": _r(r.wall_s)})
    if odo:
        end = odo["end"]
        row.update({"odo_x_mm": _r(end["x_m"] * 1e3, 1), "odo_y_mm": _r(end["y_m"] * 1e3, 1),
                    "odo_theta_deg": end["theta_deg"],
                    "odo_heading_error_deg": odo.get("heading_error_deg")})
    truth = r.truth
    if truth:
        end = truth["end_in_start_frame"]
        row.update({"true_x_mm": _r(end["x_m"] * 1e3, 1), "true_y_mm": _r(end["y_m"] * 1e3, 1),
                    "true_heading_change_deg": _r(truth["heading_change_deg"])})
    lat = r.lateral_mm()
    for k, v in enumerate(lat[:MAX_MARKS], start=1):
        row[f"lat_{k}m_mm"] = _r(v, 1)
    if "actual_turn_deg" in truth:
        row["actual_turn_deg"] = _r(truth["actual_turn_deg"])
        row["turn_error_deg"] = _r(truth["turn_error_deg"])
    if "closure_gap_m" in truth:
        row["closure_gap_mm"] = _r(truth["closure_gap_m"] * 1e3, 1)
        row["closure_heading_deg"] = _r(truth["closure_heading_error_deg"])
    if "gyro_scale_ppm" in rep:
        row["gyro_scale_ppm"] = rep["gyro_scale_ppm"]
        row["scale_end_error_deg"] = _r(rep["end_error_deg"])
    if r.experiment == "umbmark":
        eps = end_error_mm(r)
        if eps is not None:
            row["umb_eps_x_mm"], row["umb_eps_y_mm"] = _r(eps[0], 1), _r(eps[1], 1)
    for name, value in (r.control or {}).items():
        row[f"ctl_{name}"] = _r(value, 4)
    return row


def _columns(rows: Iterable[dict[str, Any]]) -> list[str]:
    cols: list[str] = []
    seen: set[str] = set()
    for row in rows:
        for key in row:
            if key not in seen:
                seen.add(key)
                cols.append(key)
    return cols


def write_runs_csv(records: Sequence[RunRecord], path: Path) -> int:
    """Write every run to ``path``; returns the number of rows."""
    rows = [flatten(r) for r in records]
    cols = _columns(rows)
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=cols, restval="", lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    return len(rows)
