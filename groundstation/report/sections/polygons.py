"""Section: polygons with and without eq. 17 closure."""

from __future__ import annotations

import math

from firmware_emulator.model_sources import robot_defaults
from groundstation.experiments import polygons
from groundstation.experiments.stats import welch
from groundstation.report import figures
from groundstation.report.markdown import Claim, image, table
from groundstation.report.sections.base import Context, Section
from protocol import PARAMS_BY_NAME


def render(ctx: Context) -> Section:
    s: polygons.Summary = ctx.rep.summaries[polygons.NAME]
    rows = [(v.shape, "gyro" if v.gyro else "encoders", "eq. 17" if v.closure else "plain",
             v.gap_by_direction_mm["ccw"].fmt(1), v.gap_by_direction_mm["cw"].fmt(1),
             v.gap_mm.fmt(1), v.abs_heading_deg.fmt(2), v.est_gap_mm.fmt(1),
             v.est_abs_heading_deg.fmt(3)) for v in s.variants]
    tab = table(("shape", "heading from", "turns", "true gap, ccw (mm)", "true gap, cw (mm)",
                 "true gap, both (mm)", "true abs heading error (deg)", "estimated gap (mm)",
                 "estimated abs heading error (deg)"), rows, "lllrrrrrr")
    f_tracks = ctx.figure("fig_polygon_tracks.png", lambda p: figures.polygon_tracks(s, p))
    f_gaps = ctx.figure("fig_polygon_gaps.png", lambda p: figures.polygon_gaps(s, p))
    eb = robot_defaults().wheelbase_ratio
    claims = []
    lines = []
    for n, shape in polygons.SHAPES.items():
        closed, plain = s.variant(n, True, True), s.variant(n, True, False)
        enc = s.variant(n, False, True)
        pr = s.pair(n, True)
        # paired (same seed and direction), closure minus plain: better when the whole 95 %
        # interval lies below 0
        neg = {k: (None if sp.n < 2 else sp.ci95[1] < 0.0) for k, sp in (
            ("gap", pr.gap_mm), ("head", pr.abs_heading_deg), ("est", pr.est_abs_heading_deg))}
        if None in neg.values():
            holds: bool | str | None = None
        elif neg["gap"] and neg["head"]:
            holds = True
        elif neg["est"] or neg["gap"] or neg["head"]:
            holds = "partly"
        else:
            holds = False
        lo, hi = welch(enc.gap_mm, closed.gap_mm)
        enc_holds = None if lo != lo else lo > 0.0
        claims.append(Claim(f"{shape} at 0.32 m/s",
                            "\"polygon tracks are finally closed\" (eq. 17)",
                            f"true gap {closed.gap_mm.mean:.0f} mm / "
                            f"{closed.abs_heading_deg.mean:.2f} deg with closure, "
                            f"{plain.gap_mm.mean:.0f} mm / {plain.abs_heading_deg.mean:.2f} deg "
                            f"without; paired closure - plain: gap {pr.gap_mm.fmt_ci(0, 'mm')}, "
                            f"|heading| {pr.abs_heading_deg.fmt_ci(2, 'deg')}, estimated "
                            f"|heading| {pr.est_abs_heading_deg.fmt_ci(3, 'deg')}", holds))
        claims.append(Claim(f"{shape}, gyro against encoders, both ways round",
                            "(turns improved with the gyro)",
                            f"closed gap {closed.gap_mm.mean:.0f} mm with the gyro, "
                            f"{enc.gap_mm.mean:.0f} mm with the encoders; encoders - gyro "
                            f"95 % CI {lo:.0f} to {hi:.0f} mm (unpaired)", enc_holds))
        lines.append(f"- **{shape}**, gyro, paired (same seed and direction, closure minus "
                     f"plain): true gap {pr.gap_mm.fmt(1, 'mm')}, true |heading| "
                     f"{pr.abs_heading_deg.fmt(2, 'deg')}, estimated |heading| "
                     f"{pr.est_abs_heading_deg.fmt(3, 'deg')}.")
        lines.append(f"- **{shape}**, gyro: with eq. 17 the robot's *own* final heading error "
                     f"falls from {plain.est_abs_heading_deg.mean:.3f} to "
                     f"{closed.est_abs_heading_deg.mean:.3f} deg, the true one goes "
                     f"{plain.abs_heading_deg.mean:.2f} -> {closed.abs_heading_deg.mean:.2f} deg "
                     f"and the true gap {plain.gap_mm.mean:.0f} -> {closed.gap_mm.mean:.0f} mm; "
                     f"with the encoders alone the closed {shape} misses by "
                     f"{enc.gap_mm.fmt(0, 'mm')}.")
    b_true = robot_defaults().true_wheelbase_m
    curve = math.degrees((robot_defaults().effective_diameter_ratio - 1.0) / b_true * s.side_m)
    short = {n: 360.0 / n * (1.0 - 1.0 / eb) for n in polygons.SHAPES}
    enc_sq = s.variant(4, False, True)
    tol = PARAMS_BY_NAME["turn_tolerance"].default / 1e3
    gyro_vars = [v for v in s.variants if v.gyro]
    est_plain = sum(v.est_abs_heading_deg.mean for v in gyro_vars if not v.closure) / 2
    est_closed = sum(v.est_abs_heading_deg.mean for v in gyro_vars if v.closure) / 2
    pairs = [s.pair(n, True) for n in polygons.SHAPES]
    pair_gap = " and ".join(f"{p.gap_mm.mean:+.1f} ± {p.gap_mm.std:.1f} mm" for p in pairs)
    pair_est = " and ".join(f"{-p.est_abs_heading_deg.mean:.2f} deg" for p in pairs)
    text = f"""## 6. Polygons and eq. 17 closure

A triangle and a square of {s.side_m:g} m sides at 0.32 m/s (the paper gives no size), with the gyro
and with the encoders only, both ways round (left turns, "ccw", and right turns, "cw"), each with
plain turns ("closure 0": every turn is 360/n from wherever
the side ended, so the sides' heading errors accumulate) and with eq. 17 ("closure 1": every turn
is 360/n - dtheta_i, so the last heading is theta_n = -sum(dtheta_i) and each side holds its ideal
heading). The closure gap is the true end pose against the true start pose.

{tab}

{chr(10).join(lines)}

{image(f_tracks, "polygon tracks")}

{image(f_gaps, "closure gaps")}

**The paper**: "the polygon tracks are finally closed using the method introduced in part III-B"
(no numbers). **Here**: closure does what eq. 17 promises *in the robot's own frame*: it carries
each side's leftover heading error into the next turn, so the heading the robot measures comes
back to its start (with the gyro, {est_plain:.2f} deg left over with plain turns, {est_closed:.2f}
deg with closure, mean over both shapes). But the moves leave little over to begin with (each
turn ends within the ±{tol:g} deg turn tolerance, each side within the dead zone), so the true gap
is set by what closure cannot see - an error in the heading *sensor* itself: the gyro's scale
factor (what the scale calibration left, section 5) and its residual bias, or, without the
gyro, the effective wheelbase (every turn {eb - 1:.1%} short by the encoders' own measure) and
the unequal diameters (every side an arc),
which is why the encoder-only polygons stay open with or without closure. Each run of a
setting is its own boot with its seed, so closure and plain turns meet the same sensor errors:
paired, closure changes the true gap by {pair_gap} (within the noise of the runs), while it
removes {pair_est} of the robot's own heading error. Eq. 17 closes the polygon the robot
believes it drove; it closes the real one only as well as the heading sensor is right.

**Why both directions.** With the encoders alone the two systematic errors of the wheels nearly
cancel on a counter-clockwise square of this size: unequal diameters curve each {s.side_m:g} m
side {curve:.2f} deg to the left, and the effective wheelbase makes each left turn fall
{short[4]:.2f} deg short of 90 deg (triangle: {short[3]:.2f} deg short of 120 deg). Clockwise the
same two errors add up: the encoder-only square closes to
{enc_sq.gap_by_direction_mm["ccw"].mean:.0f} mm counter-clockwise but misses by
{enc_sq.gap_by_direction_mm["cw"].mean:.0f} mm clockwise. One direction can hide a systematic
error; that is why Borenstein & Feng's test (section 8), and these polygons, go both ways.
"""
    return Section(text, claims)
