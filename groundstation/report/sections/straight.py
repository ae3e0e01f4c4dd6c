"""Section: straight runs (the paper's Fig. 7 and Fig. 8)."""

from __future__ import annotations

import itertools

from firmware_emulator.model_sources import gyro_defaults, robot_defaults
from groundstation.experiments import straight
from groundstation.experiments.plan import CALIBRATE_S
from groundstation.experiments.stats import positive, versus_paper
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
    worse, seeds = s.paired_slower_worse
    pr = s.paired_ratio
    slow_u, fast_u, (dlo, dhi) = s.unpaired
    emg = s.encoders_minus_gyro
    v_lo, v_hi = straight.SPEEDS_M_S[0], straight.SPEEDS_M_S[-1]
    # the paper's trend, two ways: paired (same seed, both speeds; the ratio's CI above 1) and
    # unpaired (disjoint seeds, independent calibrations; the difference's CI above 0)
    paired_ok = pr.n >= 2 and pr.ci95[0] > 1.0
    unpaired_ok = bool(dlo == dlo and dlo > 0.0)
    if not comparable or pr.n < 2:
        speed_holds: bool | str | None = None
    elif paired_ok and unpaired_ok and monotone:
        speed_holds = True
    elif paired_ok or unpaired_ok:
        speed_holds = "partly"
    else:
        speed_holds = False
    enc_holds = positive(emg) if comparable else None
    v55 = versus_paper(g48, PAPER_MM) if comparable else None
    claims = [
        Claim("straight, gyro, 0.48 m/s",
              f"{PAPER_MM:g} mm at 10 m (0.6 %)",
              f"{g48.fmt_ci(1, 'mm')} at {d:g} m", v55),
        Claim("straight, without the gyro", "deviates \"for a long distance\" (Fig. 7)",
              f"encoders - gyro at 0.48 m/s, paired: {emg.fmt_ci(0, 'mm')}; mean ratio "
              f"{min(ratios):.1f}-{max(ratios):.1f} over the speeds" if ratios else "—",
              enc_holds),
        Claim("straight, gyro, speed", "\"the smaller the speed, the greater the error\"",
              " / ".join(f"{m:.0f} mm" for m in gyro_means) + " at "
              + " / ".join(f"{v:g}" for v in straight.SPEEDS_M_S) + f" m/s; paired "
              f"{v_lo:g}/{v_hi:g} ratio {pr.fmt_ci(2)}; unpaired difference "
              f"{slow_u.mean - fast_u.mean:.0f} mm (95 % CI {dlo:.0f} to {dhi:.0f})",
              speed_holds),
    ]
    x16, x48 = exp[0.16], exp[0.48]
    means_text = ", ".join(f"{m:.0f} mm" for m in gyro_means)
    sig_b = gyro.noise_density_dps_rt_hz / (2 * CALIBRATE_S) ** 0.5
    rates = [s.curve(True, v).turn_rate_rms_dps for v in straight.SPEEDS_M_S]
    rate_text = " / ".join(f"{r:.3f}" for r in rates)
    model_text = " / ".join(f"{exp[v].gyro_mean_abs_mm:.0f}" for v in straight.SPEEDS_M_S)
    enc_text = " / ".join(f"{s.curve(False, v).final_abs.mean:.0f}" for v in straight.SPEEDS_M_S)
    speeds_text = ", ".join(f"{v:g}" for v in straight.SPEEDS_M_S)
    rel_hw = g48.half_width / g48.mean if g48.n >= 2 and g48.mean else float("nan")
    verdict55 = {"reproduced": "inside the interval: reproduced",
                 "better": "above the whole interval: the model deviates less than the paper's "
                 "robot did",
                 "worse": "below the whole interval: the model deviates more than the paper's "
                 "robot did",
                 None: "not comparable (no interval)"}[v55]
    text = f"""## 4. Straight runs: Fig. 7 and Fig. 8

{d:g} m at 0.16, 0.32 and 0.48 m/s, with the gyro and with the encoders only (`gyro_enabled` 0),
each gyro run after a {CALIBRATE_S:g} s calibration (section 4a shows the deviation against the
calibration time). The deviation is the true lateral offset from the start line where the robot
passes each metre mark (SIM_TRUTH; the paper marked the floor beside the right wheel every
metre). Mean ± std of the absolute deviation over the runs; "model" is the first-order
prediction of the error model (below).

{main}

Mean absolute deviation (mm) at every metre mark:

{per_mark}

{image(f7, "Fig. 7 analogue: encoders only")}

{image(f8, "Fig. 8 analogue: with the gyro")}

**The paper**: with the gyro "the error is 55 mm at the speed of 0.48 m/s when it runs along a 10 m
straight line where the relative error is about 0.6 %"; without it (Fig. 7) the robot "deviates
from the specific white line for a long distance"; and "the smaller the speed is, the greater the
error is". **Here**: {g48.fmt_ci(1, 'mm')} at 0.48 m/s with the gyro; the paper's {PAPER_MM:g} mm
is {verdict55}. The interval's half-width is {rel_hw:.0%} of the mean over {g48.n} seeds. With
the gyro the mean deviations are {means_text} at {speeds_text} m/s.

**Design.** Every run is its own emulator boot with its seed, so for a given seed the calibration
sees the same noise at every speed (common random numbers): the speeds of a seed are compared at
the same residual gyro bias. Paired: in {worse} of {seeds} seeds every slower run deviated more;
the per-seed ratio of the {v_lo:g} m/s deviation to the {v_hi:g} m/s one is {pr.fmt_ci(2)}.
Because a shared calibration makes a paired trend close to certain by construction, an unpaired
check uses independent draws: the {v_lo:g} m/s runs of the first half of the seeds
({slow_u.fmt(0, 'mm')}, n = {slow_u.n}) against the {v_hi:g} m/s runs of the other half
({fast_u.fmt(0, 'mm')}, n = {fast_u.n}), disjoint units and calibrations: difference of the means
{slow_u.mean - fast_u.mean:.0f} mm, 95 % CI {dlo:.0f} to {dhi:.0f} mm (Welch).

**Why slower runs deviate more (the mechanism in the model).** The loop holds the *gyro's*
heading, so the true heading is off by whatever the gyro's integrated error is. The calibration
({CALIBRATE_S:g} s at rest) leaves a residual bias, the mean of the rate noise over the
calibration, {gyro.noise_density_dps_rt_hz:g} / sqrt(2 x {CALIBRATE_S:g}) = {sig_b:.3f} deg/s
(1 sigma); the gyro's drift and the board's warm-up (sections 2 and 5a) add to it while the robot
runs. The "RMS turn rate" column (true heading change over the run's duration) measures it:
{rate_text} deg/s at {speeds_text} m/s. A constant rate b builds the lateral offset v·b·t²/2
with t = L/v, i.e. b·L²/(2v): in the model {x16.gyro_bias_part_mm:.0f} mm (1 sigma) at 0.16 m/s
against {x48.gyro_bias_part_mm:.0f} mm at 0.48 m/s; the angle random walk during the run adds
{x16.gyro_noise_part_mm:.0f} and {x48.gyro_noise_part_mm:.0f} mm (growing as 1/sqrt(v)). Their
mean absolute sum, {model_text} mm, sits next to the measured means in the table. Without the
gyro the encoder loop keeps the wheel *counts* equal, so the unequal diameters (effective E_d =
{robot.effective_diameter_ratio:.4f}) curve the path by (E_d - 1)/b whatever the speed:
{exp[0.48].encoders_mm:.0f} mm at 10 m in the model; measured {enc_text} mm at {speeds_text} m/s;
the floor map (fixed in space) adds a part that depends on the seed (the floor), not on the speed.
"""
    if not comparable:
        text += "\n(Shorter than the paper's 10 m: the 55 mm comparison does not apply.)\n"
    return Section(text, claims)
