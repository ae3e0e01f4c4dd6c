"""Section: the gyro's noise and the heading loop checked as an engineer would (Allan deviation
at rest; the loop gain, margins and a step identified from the emulated loop)."""

from __future__ import annotations

from groundstation.experiments import allan, loop
from groundstation.report import figures
from groundstation.report.markdown import Claim, image, table
from groundstation.report.sections.base import Context, Section
from protocol import PARAMS_BY_NAME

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

"""
    text += _loop(ctx)
    return Section(text, [claim])


def _loop(ctx: Context) -> str:
    quick = ctx.rep.options.quick
    r = loop.identify(ctx.rep.options.seed,
                      loop.QUICK_OMEGAS_RAD_S if quick else loop.OMEGAS_RAD_S)
    rows = [(f"{w:g}", f"{g:.3f}", f"{p:.1f}") for w, g, p in zip(
        r.omegas, r.gain, r.phase_deg, strict=True)]
    tab = table(("w (rad/s)", "|L(jw)|", "arg L (deg)"), rows, "rrr")
    fig = ctx.figure("fig_loop.png", lambda p: figures.bode(
        r.omegas, r.gain, r.phase_deg, r.crossover_rad_s, r.phase_margin_deg, r.step_t_s,
        r.step_heading_deg, p))
    under = min(r.step_heading_deg)
    outside = [t for t, h in zip(r.step_t_s, r.step_heading_deg, strict=True) if abs(h) >= 0.1]
    settle = outside[-1] + loop.PERIOD_S if outside else 0.0  # within 0.1 deg from here on
    settled = (f"stays within 0.1 deg from {settle:.2f} s on" if settle <= r.step_t_s[-1]
               else "is not yet back within 0.1 deg")
    kp = PARAMS_BY_NAME["kp"]
    return f"""
## 8b. The heading loop: frequency response and margins, identified

A calibrated robot (seed {ctx.rep.options.seed}) drives straight at 0.32 m/s while a sinusoidal
yaw-rate disturbance is added to the body (heading amplitude {loop.AMPLITUDE_DEG:g} deg, twenty
times the dead zone); correlating the true heading with the disturbance's own heading over three
whole periods gives the sensitivity S(jw) and the loop gain L = 1/S - 1 (`groundstation/
experiments/loop.py`): measured on the emulated loop (firmware, motor lag, link, gyro filter),
not computed from a model of it. The parameter table's comment on `kp` (protocol/params.py)
claims a crossover of about 5 rad/s and about 60 deg of phase margin for kp =
{kp.to_unit(kp.default):g} {kp.unit}; identified here: crossover {r.crossover_rad_s:.2f} rad/s,
phase margin {r.phase_margin_deg:.0f} deg.

{tab}

{image(fig, "identified loop gain and step")}

A 1 deg heading kick in one period: the heading returns through zero to {under:.3f} deg and
{settled} (of the {r.step_t_s[-1]:g} s recorded).
"""
