"""Experiment 5: UMBmark (Borenstein & Feng, 1996), a bidirectional square test.

The robot drives a 4 m x 4 m square by its own heading and odometry, clockwise and
counter-clockwise, N runs each, with and without the gyro. For each run the return-position
error is the true end position (SIM_TRUTH) minus the position the robot computed (MOVE_RESULT's
odometry end, same start frame): ``eps = x_abs - x_calc``. For each direction the centre of
gravity of the end errors is ``(x_cg, y_cg)``, ``r_cg = hypot(x_cg, y_cg)``, and the measure of
systematic odometry error is ``E_max,syst = max(r_cg,cw, r_cg,ccw)``.

The robot steers to the ideal absolute headings of its own estimate (the firmware's eq. 17
closure), as a robot programmed to drive a square by dead reckoning does. UMBmark separates the
two dominant systematic errors: a wrong effective wheelbase turns every corner short or long by
alpha (both clusters shift the same way); unequal wheel diameters curve every side by beta
(the clusters move apart). :func:`fit_alpha_beta` recovers alpha and beta from the two centres
of gravity by fitting the square's geometry (no small-angle formula, so no sign convention to
get wrong), and :func:`implied_errors` turns them into Borenstein & Feng's E_b and E_d.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from groundstation.experiments.plan import (
    Job,
    MoveTask,
    Options,
    RunRecord,
    scale_calibration_task,
)
from groundstation.experiments.stats import Spread
from groundstation.moves import MoveSpec
from protocol import PARAMS_BY_NAME

NAME = "umbmark"
TITLE = "UMBmark bidirectional square"
SPEED_M_S = 0.32
SIDE_M = 4.0
QUICK_SIDE_M = 1.0


def side(opts: Options) -> float:
    return QUICK_SIDE_M if opts.quick else SIDE_M


def plan(opts: Options) -> list[Job]:
    s = side(opts)
    tasks = tuple(MoveTask(f"UMBmark {s:g} m {'cw' if cw else 'ccw'}",
                           MoveSpec("polygon", sides=4, side_m=s, speed_m_s=SPEED_M_S,
                                    closure=True, clockwise=cw),
                           tags={"direction": "cw" if cw else "ccw"}) for cw in (True, False))
    # the gyro's scale first, as for polygons (not in the quick version: turns exercises it)
    cal = () if opts.quick else (scale_calibration_task(SPEED_M_S),)
    return [Job(NAME, "square", seed, gyro, (*cal, *tasks) if gyro else tasks)
            for seed in opts.seeds for gyro in (True, False)]


def end_error_mm(r: RunRecord) -> tuple[float, float] | None:
    """(eps_x, eps_y) = true end - odometry end, in mm, in the move's start frame."""
    truth = r.truth.get("end_in_start_frame")
    odo = r.odometry.get("end")
    if not truth or not odo:
        return None
    return ((truth["x_m"] - odo["x_m"]) * 1e3, (truth["y_m"] - odo["y_m"]) * 1e3)


def square_end(alpha_deg: float, beta_deg: float, side_m: float, clockwise: bool
               ) -> tuple[float, float]:
    """End point (m) of a square whose every corner turns ``alpha`` short and every side
    curves left by ``beta`` (its heading change along the side), starting at the origin along
    +x (REP-103). The robot believes it drove a perfect square."""
    x = y = th = 0.0
    turn = math.radians(90.0 - alpha_deg) * (-1.0 if clockwise else 1.0)
    b = math.radians(beta_deg)
    chord = side_m if abs(b) < 1e-12 else 2.0 * side_m * math.sin(b / 2.0) / b
    for _ in range(4):
        x += chord * math.cos(th + b / 2.0)
        y += chord * math.sin(th + b / 2.0)
        th += b + turn
    return x, y


def fit_alpha_beta(cg_cw_mm: tuple[float, float], cg_ccw_mm: tuple[float, float],
                   side_m: float) -> tuple[float, float]:
    """alpha, beta (deg) whose squares end at the two centres of gravity (least squares)."""
    target = np.array([*cg_cw_mm, *cg_ccw_mm]) / 1e3

    def model(p: np.ndarray) -> np.ndarray:
        return np.array([*square_end(p[0], p[1], side_m, True),
                         *square_end(p[0], p[1], side_m, False)])

    p = np.zeros(2)
    for _ in range(8):  # Gauss-Newton; the problem is nearly linear
        r = model(p) - target
        jac = np.empty((4, 2))
        for j in range(2):
            dp = np.zeros(2)
            dp[j] = 1e-4
            jac[:, j] = (model(p + dp) - model(p - dp)) / 2e-4
        step, *_ = np.linalg.lstsq(jac, -r, rcond=None)
        p = p + step
        if float(np.max(np.abs(step))) < 1e-9:
            break
    return float(p[0]), float(p[1])


def implied_errors(alpha_deg: float, beta_deg: float, side_m: float,
                   wheelbase_m: float) -> tuple[float, float]:
    """Borenstein & Feng's corrections: E_b = 90 / (90 - alpha); with the radius of the side's
    arc R = (L / 2) / sin(beta / 2), E_d = D_R / D_L = (R + b / 2) / (R - b / 2)."""
    e_b = 90.0 / (90.0 - alpha_deg)
    if abs(beta_deg) < 1e-12:
        return e_b, 1.0
    radius = (side_m / 2.0) / math.sin(math.radians(beta_deg) / 2.0)
    return e_b, (radius + wheelbase_m / 2.0) / (radius - wheelbase_m / 2.0)


@dataclass(frozen=True)
class Cluster:
    gyro: bool
    direction: str
    points_mm: list[tuple[float, float]]
    x_cg_mm: float
    y_cg_mm: float
    r_cg_mm: float
    spread_mm: Spread  # distance of each point from the centre of gravity


@dataclass(frozen=True)
class Result:
    gyro: bool
    cw: Cluster
    ccw: Cluster
    alpha_deg: float
    beta_deg: float
    e_b: float
    e_d: float

    @property
    def e_max_syst_mm(self) -> float:
        return max(self.cw.r_cg_mm, self.ccw.r_cg_mm)


@dataclass(frozen=True)
class Summary:
    side_m: float
    results: list[Result]

    def result(self, gyro: bool) -> Result:
        return next(r for r in self.results if r.gyro == gyro)


def _cluster(records: Sequence[RunRecord], gyro: bool, direction: str) -> Cluster:
    pts = [p for r in records if r.ok and r.gyro == gyro and r.tags.get("direction") == direction
           for p in [end_error_mm(r)] if p is not None]
    if not pts:
        nan = float("nan")
        return Cluster(gyro, direction, [], nan, nan, nan, Spread.of([]))
    xc = sum(p[0] for p in pts) / len(pts)
    yc = sum(p[1] for p in pts) / len(pts)
    return Cluster(gyro, direction, pts, xc, yc, math.hypot(xc, yc),
                   Spread.of(math.hypot(p[0] - xc, p[1] - yc) for p in pts))


def nominal_wheelbase_m() -> float:
    """The firmware's nominal wheelbase b (parameter ``wheelbase``, raw 0.1 mm)."""
    pdef = PARAMS_BY_NAME["wheelbase"]
    return pdef.default * 10.0 ** pdef.scale_exp / 1e3


def summarise(records: Sequence[RunRecord], opts: Options,
              wheelbase_m: float | None = None) -> Summary:
    b = nominal_wheelbase_m() if wheelbase_m is None else wheelbase_m
    out = []
    s = side(opts)
    for gyro in (True, False):
        cw, ccw = _cluster(records, gyro, "cw"), _cluster(records, gyro, "ccw")
        if cw.points_mm and ccw.points_mm:
            alpha, beta = fit_alpha_beta((cw.x_cg_mm, cw.y_cg_mm), (ccw.x_cg_mm, ccw.y_cg_mm), s)
            e_b, e_d = implied_errors(alpha, beta, s, b)
        else:
            alpha = beta = e_b = e_d = float("nan")
        out.append(Result(gyro, cw, ccw, alpha, beta, e_b, e_d))
    return Summary(s, out)
