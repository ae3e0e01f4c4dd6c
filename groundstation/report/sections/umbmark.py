"""Section: the UMBmark bidirectional square test."""

from __future__ import annotations

from firmware_emulator.model_sources import robot_defaults
from groundstation.experiments import umbmark
from groundstation.report import figures
from groundstation.report.markdown import Claim, image, num, table
from groundstation.report.sections.base import Context, Section


def render(ctx: Context) -> Section:
    s: umbmark.Summary = ctx.rep.summaries[umbmark.NAME]
    rows = []
    for res in s.results:
        for cl in (res.cw, res.ccw):
            rows.append(("gyro" if res.gyro else "encoders", cl.direction, len(cl.points_mm),
                         num(cl.x_cg_mm, 1), num(cl.y_cg_mm, 1), num(cl.r_cg_mm, 1),
                         cl.spread_mm.fmt(1)))
    tab = table(("heading from", "direction", "runs", "x_c.g. (mm)", "y_c.g. (mm)",
                 "r_c.g. (mm)", "spread about c.g. (mm)"), rows, "llrrrrr")
    robot = robot_defaults()
    fit_rows = [("gyro" if r.gyro else "encoders", num(r.e_max_syst_mm, 1), f"{r.alpha_deg:+.3f}",
                 f"{r.beta_deg:+.3f}", f"{r.e_b:.4f}", f"{r.e_d:.4f}") for r in s.results]
    fits = table(("heading from", "E_max,syst (mm)", "alpha (deg/corner)", "beta (deg/side)",
                  "implied E_b", "implied E_d"), fit_rows, "lrrrrr")
    fig = ctx.figure("fig_umbmark.png", lambda p: figures.umbmark_errors(s, p))
    g, e = s.result(True), s.result(False)
    claims = [Claim("UMBmark E_max,syst", "(not in the paper; Borenstein & Feng's measure)",
                    f"{g.e_max_syst_mm:.0f} mm with the gyro, {e.e_max_syst_mm:.0f} mm without",
                    g.e_max_syst_mm < e.e_max_syst_mm)]
    text = f"""## 8. UMBmark: the bidirectional square

Borenstein & Feng's benchmark (1996): a {s.side_m:g} m x {s.side_m:g} m square at 0.32 m/s, driven
by the robot's own heading and odometry (the firmware steers to the ideal absolute headings of its
own estimate, eq. 17 closure), {len(g.cw.points_mm)} run(s) clockwise and {len(g.ccw.points_mm)}
counter-clockwise, with and without the gyro. For each run the return-position error is
eps = true end position (SIM_TRUTH) - the position the robot computed (MOVE_RESULT, the same start
frame); per direction the centre of gravity (x_c.g., y_c.g.) of the errors, its distance r_c.g., and
E_max,syst = max(r_c.g.,cw, r_c.g.,ccw), the measure of systematic odometry error.

{tab}

{fits}

alpha (every corner turned short by alpha) and beta (every side curving left by beta) are fitted to
the two centres of gravity with the exact square geometry, then turned into Borenstein & Feng's
E_b = 90 / (90 - alpha) and E_d = (R + b/2) / (R - b/2), R = (L/2) / sin(beta/2). For the
encoder-only robot these should recover the emulator's true systematic errors: E_b =
{robot.wheelbase_ratio:g} and effective E_d = {robot.effective_diameter_ratio:.4f} (section 2). With
the gyro, alpha measures the gyro's scale-factor error instead, and beta what is left of the wheel
mismatch under the heading loop (nearly nothing) plus the residual bias.

{image(fig, "UMBmark end errors")}

**Here**: E_max,syst {g.e_max_syst_mm:.0f} mm with the gyro against {e.e_max_syst_mm:.0f} mm with
the encoders alone ({e.e_max_syst_mm / g.e_max_syst_mm:.1f} times smaller). The encoder-only
clusters move the same way in both directions (the effective wheelbase turns every corner
short), and apart (the wheel diameters curve every side); the gyro removes most of both,
leaving its scale-factor error at the corners and its residual bias along the sides.
"""
    return Section(text, claims)
