"""Section: temperature compensation on long runs, and the turn feed-forward's lead."""

from __future__ import annotations

from firmware_emulator.model_sources import gyro_defaults, temperature_defaults
from groundstation.experiments import thermal, turnlead
from groundstation.experiments.plan import CALIBRATE_S
from groundstation.experiments.stats import Spread, positive
from groundstation.report.markdown import Claim, table
from groundstation.report.sections.base import Context, Section


def render(ctx: Context) -> Section:
    t: thermal.Summary = ctx.rep.summaries[thermal.NAME]
    g, temp = gyro_defaults(), temperature_defaults()
    if round(g.temp_slope_dps_per_c * 1e6) != thermal.TC_UDPS_K:
        raise ValueError("thermal.TC_UDPS_K no longer matches GyroParams.temp_slope_dps_per_c")
    gain = t.paired_gain_mm
    shift = t.paired_shift_deg
    model = thermal.warmup_heading_deg(g.temp_slope_dps_per_c, temp.warmup_c,
                                       temp.warmup_tau_s, CALIBRATE_S, t.duration_s.mean)
    # the model's warm-up turns the body clockwise (model < 0): compensation must shift the
    # end heading the other way, with 95 % confidence
    removed = positive(shift) if model < 0 else positive(Spread(-shift.mean, shift.std, shift.n))
    helped = positive(gain)
    word = {True: "it lowered the deviation (the interval lies above 0)",
            False: "the interval reaches 0 or below: no gain in |deviation| shown",
            None: "one run: no interval"}[helped]
    verdict = {True: "the interval excludes 0, on the side the model predicts",
               False: "the interval does not exclude 0 on the side the model predicts",
               None: "one run: no interval"}[removed]
    lead: turnlead.Summary = ctx.rep.summaries[turnlead.NAME]
    rows = [(p.motor_tau_ms, p.lead_ms, p.error_deg.fmt_ci(3, "deg"), p.abs_error_deg.fmt(3),
             p.duration_s.fmt(2)) for p in lead.points]
    lead_tab = table(("motor tau (ms)", "turn_lead (ms)", "turn error", "|turn error| (deg)",
                      "duration (s)"), rows, "rrlrr")
    text = f"""## 5a. A warming board: temperature compensation on long runs

After power-on the board warms by {temp.warmup_c:g} C with a {temp.warmup_tau_s:g} s time
constant (an assumption, section 2), and the null follows at
{g.temp_slope_dps_per_c:g} deg/s per C (an assumption): a bias ramp that the {CALIBRATE_S:g} s
calibration at the start cannot see. {t.distance_m:g} m at {thermal.SPEED_M_S:g} m/s with the
gyro, `gyro_tc` 0 (off) against {thermal.TC_UDPS_K} µdeg/s/K (the model's slope: an ideal
bench characterisation), the firmware reading the gyro's TEMP pin on the ADS1256's second input.

| gyro_tc | abs dev. at {t.distance_m:g} m | true end heading, signed (deg) |
|---|---|---|
| 0 | {t.off_mm.fmt_ci(1, 'mm')} | {t.off_heading_deg.fmt_ci(2)} |
| {thermal.TC_UDPS_K} | {t.on_mm.fmt_ci(1, 'mm')} | {t.on_heading_deg.fmt_ci(2)} |

The warm-up acts on every seed alike, so it shows in the *signed* end heading: paired per seed,
the compensation shifted it by {shift.fmt_ci(3, 'deg')} ({verdict}); the first-order model
(`warmup_heading_deg`: the null's rise after a {CALIBRATE_S:g} s calibration taken from
power-on, over the runs' mean {t.duration_s.mean:.0f} s) predicts a warm-up heading error of
{model:+.3f} deg, which compensation should remove. In the absolute deviation the warm-up's part
is small next to each seed's own errors: paired per seed, without minus with compensation,
{gain.fmt_ci(1, 'mm')}: {word}.

## 5b. The turn feed-forward's lead against the plant's motors

`turn_lead` is the lag the firmware assumes of its wheels (default 64 ms, taken from the
emulator's own motor model: the firmware knew the plant). Here the emulated motor controller's
time constant is {", ".join(str(x) for x in sorted({p.motor_tau_ms for p in lead.points}))} ms
(the model's 60 ms and ±50 %), each {lead.angle_deg} deg gyro turn at {turnlead.SPEED_M_S:g} m/s
{"" if ctx.rep.options.quick else "after a scale calibration "}with the default lead and with one
matched to the plant (tau + {turnlead.FRAME_MS} ms of command frame).

{lead_tab}
"""
    claims = [Claim("temperature compensation (gyro_tc) on long runs", "(future work in the "
                    "paper: \"gyro temperature drift\")",
                    f"compensation shifted the end heading {shift.fmt_ci(3, 'deg')} (the "
                    f"model's warm-up error: {model:+.3f} deg); paired gain in |deviation| "
                    f"{gain.fmt_ci(1, 'mm')}", removed)]
    return Section(text, claims)
