"""Section: dead zone and gain sweeps (what the dead zone buys)."""

from __future__ import annotations

from groundstation.experiments import sweep
from groundstation.report import figures
from groundstation.report.markdown import Claim, image, table
from groundstation.report.sections.base import Context, Section
from protocol import PARAMS_BY_NAME


def _table(s: sweep.Summary, name: str) -> str:
    unit = sweep.UNITS[name][0]
    rows = []
    for p in s.series(name):
        m = p.metrics
        rows.append((f"{p.value:g}", m["dead_zone_fraction"].fmt(2), m["du_changes_per_m"].fmt(0),
                     m["du_reversals_per_m"].fmt(1), m["du_step_rms_mm_s"].fmt(3),
                     m["heading_error_rms_deg"].fmt(3), p.final_abs_mm.fmt(1),
                     p.paired_delta_mm.fmt(1)))
    return table((f"{name} ({unit})", "periods in dead zone", "du changes / m",
                  "du reversals / m", "RMS du step (mm/s)", "RMS e(k) (deg)",
                  f"abs dev. at {s.distance_m:g} m (mm)", "change vs default, paired (mm)"),
                 rows, "rrrrrrrr")


def _gains(s: sweep.Summary) -> str:
    parts = []
    for name in ("kp", "ti"):
        pts = s.series(name)
        if len(pts) < 2:
            continue
        a, b = pts[0], pts[-1]
        m = ("du_reversals_per_m", "du_step_rms_mm_s", "heading_error_rms_deg")
        va = [a.metrics[k].mean for k in m]
        vb = [b.metrics[k].mean for k in m]
        unit = sweep.UNITS[name][0]
        parts.append(f"from {name} = {a.value:g} to {b.value:g} {unit} the correction reverses "
                     f"{va[0]:.0f} -> {vb[0]:.0f} times per metre, the RMS du step goes "
                     f"{va[1]:.3f} -> {vb[1]:.3f} mm/s and the RMS heading error "
                     f"{va[2]:.3f} -> {vb[2]:.3f} deg")
    if not parts:
        return ""
    return "The gains trade the same things: " + "; ".join(parts) + "."


def render(ctx: Context) -> Section:
    s: sweep.Summary = ctx.rep.summaries[sweep.NAME]
    fig = ctx.figure("fig_sweep.png", lambda p: figures.sweep_tradeoff(s, p))
    dz = s.series("dead_zone")
    base = sweep.defaults()
    claims = []
    verdict = ""
    if len(dz) >= 2:
        first, last = dz[0], dz[-1]
        default = next((p for p in dz if p.raw == base["dead_zone"]), None)
        rev0 = first.metrics["du_reversals_per_m"].mean
        rev_d = default.metrics["du_reversals_per_m"].mean if default else float("nan")
        rev_l = last.metrics["du_reversals_per_m"].mean
        fewer = rev_l < rev0
        claims.append(Claim("dead zone", "avoids \"modulating too frequently\"",
                            f"du reversals/m {rev0:.1f} at eps = {first.value:g} mdeg, "
                            f"{rev_d:.1f} at the default {base['dead_zone']} mdeg, "
                            f"{rev_l:.1f} at {last.value:g} mdeg; deviation at "
                            f"{s.distance_m:g} m {last.paired_delta_mm.mean:+.1f} ± "
                            f"{last.paired_delta_mm.std:.1f} mm against the default (paired)",
                            fewer))
        verdict = (f"From eps = {first.value:g} to {last.value:g} mdeg the correction reverses "
                   f"{rev0:.1f} -> {rev_l:.1f} times per metre and du changes "
                   f"{first.metrics['du_changes_per_m'].mean:.0f} -> "
                   f"{last.metrics['du_changes_per_m'].mean:.0f} times per metre, and the "
                   "share of periods in which the PID holds its output goes "
                   f"{first.metrics['dead_zone_fraction'].mean:.0%} -> "
                   f"{last.metrics['dead_zone_fraction'].mean:.0%}.")
    price = ""
    if len(dz) >= 2:
        first, last = dz[0], dz[-1]
        d = last.paired_delta_mm
        grows = d.n > 1 and d.mean > 2 * d.std / d.n ** 0.5 and d.mean > 1.0
        e0 = first.metrics["heading_error_rms_deg"].mean
        e1 = last.metrics["heading_error_rms_deg"].mean
        price = ("The dead zone buys quiet wheel commands: inside the band the PID holds its "
                 "output and the motor controller keeps its setpoints. Its price is a sluggish "
                 f"heading: the loop lets the heading error grow to the band (RMS e(k) {e0:.3f} "
                 f"-> {e1:.3f} deg) before it answers. ")
        if grows:
            price += (f"It shows in the lateral deviation: at eps = {last.value:g} mdeg the "
                      f"same seeds end {d.mean:+.1f} ± {d.std:.1f} mm further from the line "
                      "than with the default (a paired comparison, equal residual bias).")
        else:
            eps_deg = last.value / 1e3
            price += (f"The lateral deviation at the end hardly changes (paired against the same "
                      f"seed's default run: {d.mean:+.1f} ± {d.std:.1f} mm at eps = "
                      f"{last.value:g} mdeg): with eps = {eps_deg:g} deg the RMS heading error "
                      f"is {e1:.2f} deg, close to the {eps_deg / 3 ** 0.5:.2f} deg of an error "
                      f"spread evenly over ±{eps_deg:g} deg (an error parked at one edge would "
                      f"give {eps_deg:g} deg): the heading sweeps back and forth across the band "
                      "and its mean stays near zero, so the lateral error at 10 m stays set by "
                      "the gyro's residual bias (section 4), which every setting of a seed "
                      "shares. A coarse dead zone costs heading accuracy at any instant, not "
                      "position at the end of a straight run.")
        price += " " + _gains(s)
    text = f"""## 7. What the dead zone buys: sweeps of eps, Kp and Ti

Straight runs of {s.distance_m:g} m at 0.32 m/s with the gyro; one parameter at a time is changed
from the defaults (dead_zone {base['dead_zone']} mdeg, kp {base['kp'] / 1e3:g} mm/s/deg, ti
{base['ti']} ms; td {PARAMS_BY_NAME['td'].default} ms throughout) by PARAM_SET before the run. The
statistics come from TELEMETRY
received through the link at 100 Hz (every servo period: `pid_output_um_s` is the differential
speed du of eq. 14, the flag IN_DEAD_ZONE says the PID held its output): "periods in dead zone"
is the share of periods with the flag; "du changes / m" counts periods in which du changed;
"du reversals / m" counts sign changes of the correction du(k) - du(k-1) - the left/right
wheel-command corrections swapping over, i.e. chatter; "RMS e(k)" is the loop's own heading error.
The deviation is the true one (SIM_TRUTH); every setting of a seed is its own boot and meets the
same calibration noise, so "change vs default" is a paired comparison.

Dead zone:

{_table(s, "dead_zone")}

Proportional gain:

{_table(s, "kp")}

Integral time (0: no integral term):

{_table(s, "ti")}

{image(fig, "sweeps")}

**The paper**: the incremental PID has a dead zone "to avoid modulating too frequently", its range
"determined by the results of repetitious experiments", and A, B, C were tuned by trial and error.
**Here**: {verdict} {price}
"""
    return Section(text, claims)
