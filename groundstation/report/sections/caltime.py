"""Section: the headline straight run against the calibration time."""

from __future__ import annotations

import math

from firmware_emulator.model_sources import gyro_defaults
from groundstation.experiments import caltime, straight
from groundstation.experiments.plan import CALIBRATE_S
from groundstation.experiments.stats import versus_paper
from groundstation.report import figures
from groundstation.report.markdown import Claim, image, table
from groundstation.report.sections.base import Context, Section
from groundstation.report.sections.straight import PAPER_MM


def _model_mm(d: float, t: float, density: float) -> float:
    """E|y| of the first-order model at 0.48 m/s (straight.expectations, one speed)."""
    e = next(x for x in straight.expectations(d, t, density, 1.0, 0.4)
             if x.speed_m_s == caltime.SPEED_M_S)
    return e.gyro_mean_abs_mm


def render(ctx: Context) -> Section:
    s: caltime.Summary = ctx.rep.summaries[caltime.NAME]
    d = s.distance_m
    n_dens = gyro_defaults().noise_density_dps_rt_hz
    model = {p.calibrate_s: _model_mm(d, p.calibrate_s, n_dens) for p in s.points}
    rows = []
    for p in s.points:
        v = versus_paper(p.final_abs_mm, PAPER_MM) if d >= 10.0 else None
        rows.append((f"{p.calibrate_s:g}", p.final_abs_mm.fmt_ci(1),
                     f"{model[p.calibrate_s]:.0f}", p.turn_rate_dps.fmt(4),
                     f"{n_dens / math.sqrt(2 * p.calibrate_s):.4f}",
                     Claim("", "", "", v).verdict))
    tab = table(("calibration (s)", f"|dev.| at {d:g} m (mm)", "model E|y| (mm)",
                 "|turn rate| (deg/s)", "residual null, 1 sigma (deg/s)",
                 f"against the paper's {PAPER_MM:g} mm"), rows, "rrrrrl")
    fig = ctx.figure("fig_calibration_time.png", lambda path: figures.calibration_time(
        s, path, model, PAPER_MM, CALIBRATE_S))
    inside = [p.calibrate_s for p in s.points
              if versus_paper(p.final_abs_mm, PAPER_MM) == "reproduced"] if d >= 10.0 else []
    first, last = s.points[0], s.points[-1]
    ratio = (first.final_abs_mm.mean / last.final_abs_mm.mean
             if last.final_abs_mm.n and last.final_abs_mm.mean else float("nan"))
    inside_text = (", ".join(f"{t:g}" for t in inside) + " s" if inside else "none")
    text = f"""## 4a. The deviation against the calibration time

The paper gives no calibration time, and the residual null the calibration leaves (the rate
noise averaged over it, N / sqrt(2 T)) is what the loop then holds straight: {d:g} m at
{caltime.SPEED_M_S:g} m/s with the gyro, each run its own boot after a calibration of the given
length (seed s meets the same unit at every length: paired).

{tab}

{image(fig, "deviation against calibration time")}

From {first.calibrate_s:g} s to {last.calibrate_s:g} s of calibration the mean deviation falls
by a factor {ratio:.1f}. Calibration times whose interval contains the paper's {PAPER_MM:g} mm:
{inside_text}. The default, {CALIBRATE_S:g} s, was chosen from the model before these runs
(`protocol/procedures.py`: at the headline run the calibration's part of the error equals the
run's own angle random walk at about 16 s, and each halving of it costs four times the wait), not
from this table: the paper's figure is not a target.
"""
    return Section(text, [])
