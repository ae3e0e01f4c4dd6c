"""Section: fixed-angle turns, the gyro scale calibration, and E_b across its range."""

from __future__ import annotations

from firmware_emulator.model_sources import gyro_defaults, robot_defaults
from groundstation.experiments import turns
from groundstation.experiments.plan import SCALE_TURNS
from groundstation.experiments.stats import positive
from groundstation.report import figures
from groundstation.report.markdown import Claim, image, table
from groundstation.report.sections.base import Context, Section
from protocol import PARAMS_BY_NAME


def render(ctx: Context) -> Section:
    s: turns.Summary = ctx.rep.summaries[turns.NAME]
    gyro, robot = gyro_defaults(), robot_defaults()
    eb = robot.wheelbase_ratio
    if eb != turns.DEFAULT_EB:
        raise ValueError(f"turns.DEFAULT_EB {turns.DEFAULT_EB} != the model's E_b {eb}")
    resid = s.scale_residual
    pred = {True: turns.predicted_relative_error(True, resid.mean if resid.n else 0.0, eb),
            False: turns.predicted_relative_error(False, 0.0, eb)}
    angles = sorted({a for a, _ in s.phases})
    rows = []
    for a in angles:
        u, c, e = (s.phases[(a, p)] for p in turns.PHASES)
        rows.append((a, u.error_deg.fmt(2), c.error_deg.fmt(2), f"{pred[True] * a:+.2f}",
                     e.error_deg.fmt(2), f"{pred[False] * a:+.2f}"))
    tab = table(("commanded (deg)", "gyro, uncalibrated: error", "gyro, calibrated: error",
                 "model", "encoders: error", "model"), rows, "rrrrrr")
    fig = ctx.figure("fig_turns.png", lambda p: figures.turn_errors(s, p, pred))
    mu = s.mean_abs_error(True, "uncalibrated")
    mg, me = s.mean_abs_error(True), s.mean_abs_error(False)
    tol = PARAMS_BY_NAME["turn_tolerance"].default / 1e3
    cal_vs_enc = s.paired("calibrated", "encoders")
    unc_vs_enc = s.paired("uncalibrated", "encoders")
    cal_gain = s.paired("calibrated", "uncalibrated")
    sweep_rows, sweep_claims = [], []
    for ratio in turns.WHEELBASE_RATIOS:
        diff = s.eb_sweep.get(ratio)
        if diff is None or not diff.n:
            continue
        verdict = positive(diff)
        word = {True: "gyro better", False: "not shown", None: "n/a"}[verdict]
        sweep_rows.append((f"{ratio:g}", f"{(1 / ratio - 1):+.2%}", diff.fmt_ci(2, "deg"), word))
        sweep_claims.append(verdict)
    sweep_tab = table(("E_b", "encoder turn error (model)",
                       "encoders - calibrated gyro, mean |error| (paired)", "verdict"),
                      sweep_rows, "rrll")
    held = sum(1 for v in sweep_claims if v)
    claims = [
        Claim("turns 30-360 deg at 0.32 m/s, scale calibrated",
              "\"great improvement when using the angular rate sensor\"",
              f"mean abs error {mg:.2f} deg with the gyro, {me:.2f} deg without; paired "
              f"difference {cal_vs_enc.fmt_ci(2, 'deg')}", positive(cal_vs_enc)),
        Claim("turns, scale uncalibrated (the unit as it comes)", "(not in the paper)",
              f"mean abs error {mu:.2f} deg; encoders - gyro {unc_vs_enc.fmt_ci(2, 'deg')}",
              positive(unc_vs_enc)),
        Claim("turns across E_b 1.00-1.03", "(the paper gives no E_b)",
              f"calibrated gyro better in {held} of {len(sweep_claims)} E_b values",
              (True if held == len(sweep_claims) else "partly" if held else False)
              if sweep_claims and None not in sweep_claims else None),
    ]
    text = f"""## 5. Fixed-angle turns, and the gyro's scale calibration

Turns on the spot of {angles[0]} to {angles[-1]} deg at 0.32 m/s (wheel speed), counter-clockwise.
"Error" is the true heading change at rest (SIM_TRUTH) minus the commanded angle, mean ± std over
the seeds; the paper read the angle off a protractor. Each seed's gyro job turns every angle
twice: first with the unit as it comes (`gyro_scale` 1, while the unit's sensitivity lies
anywhere inside the datasheet's ±{gyro.sensitivity_tolerance:.0%}), then after `groundstation
calibrate scale` ({SCALE_TURNS} full turns, the end heading error answered by the
emulator's truth) has written the unit's scale. "Model" is the error model's prediction:
{pred[True]:+.2%} of the angle for the calibrated gyro (the scale the calibration left, measured
per seed as {resid.fmt_ci(3)} relative), {pred[False]:+.2%} for the encoders (1/E_b - 1 with
E_b = {eb:g}); on top of it each turn stops anywhere inside the ±{tol:g} deg turn tolerance, and
the floor's scrub and the gyro's residual bias act over the turn.

{tab}

{image(fig, "turn errors")}

**The paper**: "In the turning experiments, there is also great improvement when using the angular
rate sensor" (no numbers given). **Here**: mean absolute error over all angles {mu:.2f} deg with
the uncalibrated gyro, {mg:.2f} deg after the scale calibration, {me:.2f} deg with the encoders
alone. Per seed the calibration lowered the mean absolute error by {cal_gain.fmt_ci(2, 'deg')};
encoders minus calibrated gyro, per seed: {cal_vs_enc.fmt_ci(2, 'deg')}.

**Across the effective wheelbase's range.** E_b is an assumption (section 2), so the encoder-only
turns of {", ".join(str(a) for a in (turns.QUICK_SWEEP_ANGLES_DEG if ctx.rep.options.quick
else turns.SWEEP_ANGLES_DEG))} deg were repeated at each E_b of its range
(`--wheelbase-ratio`), against the same seeds' calibrated gyro turns (which do not depend on
E_b: the gyro measures the body's rotation):

{sweep_tab}
"""
    return Section(text, claims)
