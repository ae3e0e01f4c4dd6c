"""Section: straight runs (the paper's Fig. 7 and Fig. 8)."""

from __future__ import annotations

import itertools
import math

from firmware_emulator.model_sources import gyro_defaults, robot_defaults
from groundstation.experiments import straight
from groundstation.experiments.plan import CALIBRATE_S
from groundstation.report import figures
from groundstation.report.markdown import Claim, image, num, table
from groundstation.report.sections.base import Context, Section

PAPER_MM = 55.0
PAPER_SPEED = 0.48


def render(ctx: Context) -> Section:
    s: straight.Summary = ctx.rep.summaries[straight.NAME]
    d = s.distance_m
    robot, gyro = robot_defaults(), gyro_defaults()
    exp = {e.speed_m_s: e for e in straight.expectations(
        d, CALIBRATE_S, gyro.noise_density_dps_rt_hz, robot.effective_diameter_ratio,
        robot.true_wheelbase_m)}
    rows = []
    for v in straight.SPEEDS_M_S:
        g, e = s.curve(True, v), s.curve(False, v)
        ratio = e.final_abs.mean / g.final_abs.mean if g.final_abs.n and g.final_abs.mean else None
        rows.append((f"{v:g}", g.final_abs.fmt(1), num(exp[v].gyro_mean_abs_mm, 0),
                     num(g.final_abs.mean / (d * 10), 2) + " %" if g.final_abs.n else "—",
                     num(g.turn_rate_rms_dps, 3), e.final_abs.fmt(1),
                     num(exp[v].encoders_mm, 0), num(ratio, 1) + "x" if ratio else "—"))
    main = table(("speed (m/s)", f"gyro: abs dev. at {d:g} m (mm)", "model E|y| (mm)",
                  "relative", "gyro: RMS turn rate (deg/s)",
                  f"encoders: abs dev. at {d:g} m (mm)", "model (mm)", "encoders / gyro"),
                 rows, "lrrrrrrr")
    marks = []
    for gyro_on in (True, False):
        for v in straight.SPEEDS_M_S:
            c = s.curve(gyro_on, v)
            marks.append((("gyro" if gyro_on else "encoders"), f"{v:g}",
                          *(f"{m.mean:.0f}" for m in c.abs_mm)))
    n_marks = max((len(s.curve(True, v).abs_mm) for v in straight.SPEEDS_M_S), default=0)
    per_mark = table(("loop", "speed", *(f"{k + 1} m" for k in range(n_marks))), marks,
                     "ll" + "r" * n_marks)
    f7 = ctx.figure("fig7_straight_encoders.png",
                    lambda p: figures.straight_deviation(s, False, p))
    f8 = ctx.figure("fig8_straight_gyro.png", lambda p: figures.straight_deviation(s, True, p))

    g48 = s.curve(True, PAPER_SPEED).final_abs
    gyro_means = [s.curve(True, v).final_abs.mean for v in straight.SPEEDS_M_S]
    monotone = all(a > b for a, b in itertools.pairwise(gyro_means))
    ratios = [s.curve(False, v).final_abs.mean / s.curve(True, v).final_abs.mean
              for v in straight.SPEEDS_M_S if s.curve(True, v).final_abs.mean]
    comparable = d >= 10.0
    e48 = s.curve(False, PAPER_SPEED).final_abs.mean
    ratio48 = e48 / g48.mean if g48.mean else float("nan")
    worse, seeds = s.paired_slower_worse
    if not comparable:
        speed_holds: bool | str | None = None
    elif monotone and 2 * worse >= seeds:
        speed_holds = True
    elif 2 * worse >= seeds or gyro_means[0] > gyro_means[-1]:
        speed_holds = "partly"
    else:
        speed_holds = False
    claims = [
        Claim("straight, gyro, 0.48 m/s",
              f"{PAPER_MM:g} mm at 10 m (0.6 %)",
              f"{g48.fmt(1, 'mm')} at {d:g} m ({num(g48.mean / (d * 10), 2)} %)",
              (g48.mean <= PAPER_MM) if comparable else None),
        Claim("straight, without the gyro", "deviates \"for a long distance\" (Fig. 7)",
              f"{ratio48:.1f} times the gyro's deviation at 0.48 m/s, "
              f"{min(ratios):.1f}-{max(ratios):.1f} times over the speeds" if ratios else "—",
              (ratio48 >= 3.0 and min(ratios) >= 2.0) if ratios and comparable else None),
        Claim("straight, gyro, speed", "\"the smaller the speed, the greater the error\"",
              " / ".join(f"{m:.0f} mm" for m in gyro_means) + " at "
              + " / ".join(f"{v:g}" for v in straight.SPEEDS_M_S) + f" m/s; in {worse} of "
              f"{seeds} seeds every slower run deviated more", speed_holds),
    ]
    x16, x48 = exp[0.16], exp[0.48]
    means_text = ", ".join(f"{m:.0f} mm" for m in gyro_means)
    sig_b = gyro.noise_density_dps_rt_hz / (2 * CALIBRATE_S) ** 0.5
    rates = [s.curve(True, v).turn_rate_rms_dps for v in straight.SPEEDS_M_S]
    rate_text = " / ".join(f"{r:.3f}" for r in rates)
    scaled_text = " / ".join(
        f"{(2 / math.pi) ** 0.5 * math.radians(r) * d * d / (2 * v) * 1e3:.0f}"
        for r, v in zip(rates, straight.SPEEDS_M_S, strict=True))
    enc_text = " / ".join(f"{s.curve(False, v).final_abs.mean:.0f}" for v in straight.SPEEDS_M_S)
    speeds_text = ", ".join(f"{v:g}" for v in straight.SPEEDS_M_S)
    text = f"""## 4. Straight runs: Fig. 7 and Fig. 8

{d:g} m at 0.16, 0.32 and 0.48 m/s, with the gyro and with the encoders only (`gyro_enabled` 0).
The deviation is the true lateral offset from the start line where the robot passes each metre
mark (SIM_TRUTH; the paper marked the floor beside the right wheel every metre). Mean ± std of
the absolute deviation over the runs; "model" is the first-order prediction of the error model
(below).

{main}

Mean absolute deviation (mm) at every metre mark:

{per_mark}

{image(f7, "Fig. 7 analogue: encoders only")}

{image(f8, "Fig. 8 analogue: with the gyro")}

**The paper**: with the gyro "the error is 55 mm at the speed of 0.48 m/s when it runs along a 10 m
straight line where the relative error is about 0.6 %"; without it (Fig. 7) the robot "deviates
from the specific white line for a long distance"; and "the smaller the speed is, the greater the
error is". **Here**: {g48.fmt(1, 'mm')} at 0.48 m/s with the gyro; the encoder-only runs deviate
{min(ratios):.0f} to {max(ratios):.0f} times more; with the gyro the mean deviations are
{means_text} at {speeds_text} m/s.

**Design.** Every run is its own emulator boot with its seed, so for a given seed the calibration
sees the same noise at every speed (common random numbers): the three speeds of a seed are
compared at the same residual gyro bias, and the difference between them is the speed's. In
{worse} of {seeds} seeds the 0.16 m/s run deviated more than the 0.32 m/s run, and that more
than the 0.48 m/s run. The means over only {seeds} runs carry a sampling error of about a third
of their value (the spread column), which is why a paired comparison is the fairer test.

**Why slower runs deviate more (the mechanism in the model).** The loop holds the *gyro's*
heading, so the true heading is off by whatever the gyro's integrated error is. The calibration
({CALIBRATE_S:g} s at rest) leaves a residual bias, the mean of the rate noise over the
calibration, about {gyro.noise_density_dps_rt_hz:g} / sqrt(2 x {CALIBRATE_S:g}) =
{gyro.noise_density_dps_rt_hz / (2 * CALIBRATE_S) ** 0.5:.3f} deg/s (1 sigma). The body then
turns at that rate for the whole run: the "RMS turn rate" column (true heading change over the
run's duration) is about the same at every speed, because the residual bias does not depend on
the speed ({rate_text} deg/s measured, {sig_b:.3f} deg/s expected for the bias, a little more
with the noise of the run; five seeds share these five calibrations at all speeds, so their
luck shows in every speed alike: scaled to the measured rate the expected means are
{scaled_text} mm, close to the measured ones). The lateral offset it builds is v·b·t²/2 with
t = L/v, i.e. b·L²/(2v): for the same
10 m three times larger at 0.16 m/s ({x16.gyro_bias_part_mm:.0f} mm, 1 sigma) than at 0.48 m/s
({x48.gyro_bias_part_mm:.0f} mm). The angle random walk during the run adds less, and also
grows at lower speed, as 1/sqrt(v) ({x16.gyro_noise_part_mm:.0f} and
{x48.gyro_noise_part_mm:.0f} mm). The same mechanism acts on a real robot: the bias left after
calibration integrates over a longer time at a slower speed (the paper names the gyro's drift
and the A/D precision as the future work that would shrink it). Without the gyro the encoder
loop keeps the wheel *counts* equal, so the unequal diameters (effective E_d =
{robot.effective_diameter_ratio:.4f}) curve the path by (E_d - 1)/b whatever the speed:
{exp[0.48].encoders_mm:.0f} mm at 10 m in the model; measured {enc_text} mm, the spread coming
from the floor disturbance, which the encoders cannot see and the gyro can.
"""
    if not comparable:
        text += "\n(Shorter than the paper's 10 m: the 55 mm comparison does not apply.)\n"
    return Section(text, claims)
