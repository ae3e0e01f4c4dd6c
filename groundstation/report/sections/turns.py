"""Section: fixed-angle turns."""

from __future__ import annotations

from firmware_emulator.model_sources import gyro_defaults, robot_defaults
from groundstation.experiments import turns
from groundstation.report import figures
from groundstation.report.markdown import Claim, image, table
from groundstation.report.sections.base import Context, Section
from protocol import PARAMS_BY_NAME


def render(ctx: Context) -> Section:
    s: turns.Summary = ctx.rep.summaries[turns.NAME]
    sf = gyro_defaults().scale_factor_error
    eb = robot_defaults().wheelbase_ratio
    pred = {g: turns.predicted_relative_error(g, sf, eb) for g in (True, False)}
    angles = sorted({r.angle_deg for r in s.rows})
    rows = []
    for a in angles:
        g, e = s.row(a, True), s.row(a, False)
        rows.append((a, g.actual_deg.fmt(2), g.error_deg.fmt(2), f"{pred[True] * a:+.2f}",
                     e.actual_deg.fmt(2), e.error_deg.fmt(2), f"{pred[False] * a:+.2f}"))
    tab = table(("commanded (deg)", "gyro: actual (deg)", "gyro: error", "model",
                 "encoders: actual (deg)", "encoders: error", "model"), rows, "rrrrrrr")
    fig = ctx.figure("fig_turns.png", lambda p: figures.turn_errors(s, p, pred))
    mg, me = s.mean_abs_error(True), s.mean_abs_error(False)
    tol = PARAMS_BY_NAME["turn_tolerance"].default / 1e3
    claims = [Claim("turns 30-360 deg at 0.32 m/s",
                    "\"great improvement when using the angular rate sensor\"",
                    f"mean abs error {mg:.2f} deg with the gyro, {me:.2f} deg without",
                    mg < me / 2 if mg == mg and me == me else None)]
    text = f"""## 5. Fixed-angle turns

Turns on the spot of {angles[0]} to {angles[-1]} deg at 0.32 m/s (wheel speed), counter-clockwise.
"Actual" is the true heading change at rest (SIM_TRUTH); the paper read it off a protractor.
"Model" is the error model's prediction (actual - commanded = {pred[True]:+.2%} of the angle with
the gyro, from its {sf:.1%} scale-factor error; {pred[False]:+.2%} with the encoders, from the
effective wheelbase E_b = {eb:g}, section 3); on top of it each turn stops anywhere inside the
±{tol:g} deg turn tolerance and the gyro's residual bias acts over the turn's few seconds.

{tab}

{image(fig, "turn errors")}

**The paper**: "In the turning experiments, there is also great improvement when using the angular
rate sensor" (no numbers given). **Here**: mean absolute error over all angles {mg:.2f} deg with the
gyro against {me:.2f} deg with the encoders alone ({me / mg:.1f} times smaller with the gyro). Both
errors grow with the angle, as scale errors do; the gyro's is set by its scale-factor calibration,
the encoders' by the effective wheelbase, which no encoder can observe.
"""
    return Section(text, claims)
