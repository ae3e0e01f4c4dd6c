"""Section: the gyro's noise checked as an engineer would (Allan deviation at rest)."""

from __future__ import annotations

from groundstation.experiments import allan
from groundstation.report import figures
from groundstation.report.markdown import Claim, image, table
from groundstation.report.sections.base import Context, Section

TAUS_LISTED = (0.01, 0.1, 1.0, 10.0, 100.0)


def render(ctx: Context) -> Section:
    quick = ctx.rep.options.quick
    r = allan.run(allan.QUICK_DURATION_S if quick else allan.DURATION_S, ctx.rep.options.seed)
    rows = []
    for tau in TAUS_LISTED:
        if tau > r.taus_s[-1]:
            continue
        i = int(abs(r.taus_s - tau).argmin())
        rows.append((f"{r.taus_s[i]:g}", f"{r.adev_dps[i]:.4f}", f"{r.white_dps[i]:.4f}",
                     f"{r.adev_dps[i] / r.white_dps[i]:.2f}"))
    tab = table(("tau (s)", "Allan deviation (deg/s)", "N / sqrt(2 tau) (deg/s)", "ratio"),
                rows, "rrrr")
    fig = ctx.figure("fig_allan.png", lambda p: figures.allan(
        r.taus_s, r.adev_dps, r.white_dps, p,
        f"Allan deviation at rest, {r.duration_s / 60:g} min of device time"))
    expected = r.density_dps_rt_hz / 2 ** 0.5
    rel = r.measured_at_1s_dps / expected - 1.0
    ok = abs(rel) < 0.1 if not quick else None
    claim = Claim("gyro noise at rest (Allan deviation at 1 s)",
                  f"datasheet {r.density_dps_rt_hz:g} deg/s/sqrt(Hz): {expected:.4f} deg/s",
                  f"{r.measured_at_1s_dps:.4f} deg/s ({rel:+.1%}), ARW "
                  f"{r.arw_deg_rt_h:.2f} deg/sqrt(h)", ok)
    text = f"""## 8a. The gyro's noise: Allan deviation from a run at rest

{r.duration_s / 60:g} minutes of device time at rest (seed {ctx.rep.options.seed}): the emulated
ADXRS150 and ADS1256 sampled every 100 µs, each servo period's 100 samples summed into a rate as
the firmware does, and the overlapping Allan deviation (IEEE Std 952) of those 10 ms rates. For
white rate noise of the datasheet's one-sided density N = {r.density_dps_rt_hz:g}
deg/s/sqrt(Hz) it is N / sqrt(2 tau): {expected:.4f} deg/s at 1 s. Measured at 1 s:
{r.measured_at_1s_dps:.4f} deg/s ({rel:+.1%}), an angle random walk of {r.arw_deg_rt_h:.2f}
deg/sqrt(h). Below about 0.1 s the 40 Hz filter lowers it; at long tau the bias drift and the
board's warm-up (on by default) raise it above the white line; its minimum is
{r.min_adev_dps:.4f} deg/s at tau = {r.min_tau_s:.0f} s.

{tab}

{image(fig, "Allan deviation")}

Not done here: the servo loop's step response and Bode plot with gain and phase margins
identified from the emulated loop (issue 15 item 14, second half).
"""
    return Section(text, [claim])
