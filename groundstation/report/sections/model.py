"""Section: the emulator's parameters and their documented sources, and the changed default."""

from __future__ import annotations

from firmware_emulator.model_sources import gyro_defaults, robot_defaults
from groundstation.experiments import turns
from groundstation.report.markdown import table
from groundstation.report.sections.base import Context, Section
from groundstation.report.sources import firmware_parameters, format_value, hardware_sources

PREVIOUS_WHEELBASE_RATIO = 1.002
"""The default of RobotParams.wheelbase_ratio before issue 7 (see section 3)."""


def _grouped() -> list[tuple[str, str, str, str]]:
    """One row per documented source: the fields a docstring bullet covers together."""
    groups: dict[tuple[str, str], list[tuple[str, str]]] = {}
    for src in hardware_sources():
        groups.setdefault((src.model, src.source), []).append(
            (f"`{src.field}`", format_value(src.value)))
    return [(model, ", ".join(f for f, _ in fields), ", ".join(v for _, v in fields), text)
            for (model, text), fields in groups.items()]


def render(ctx: Context) -> Section:
    hw = table(("model", "field(s)", "default(s) (from the code)",
                "documented source (docstring)"), _grouped(), "llll")
    fw = table(("parameter", "default", "unit", "meaning (protocol/params.py)"),
               ((f"`{p.name}`", format_value(p.value), p.unit, p.doc)
                for p in firmware_parameters()), "lrll")
    robot, gyro = robot_defaults(), gyro_defaults()
    sf = gyro.scale_factor_error
    enc_now = turns.predicted_relative_error(False, sf, robot.wheelbase_ratio)
    enc_before = turns.predicted_relative_error(False, sf, PREVIOUS_WHEELBASE_RATIO)
    gyr = turns.predicted_relative_error(True, sf, robot.wheelbase_ratio)
    text = f"""## 2. The emulator's error model

Generated from the hardware models' dataclasses (`firmware_emulator/hardware/*.py`): each
default is read from the code, and its source is the docstring text that documents it. Every run
used these defaults; only the firmware parameters named in a section were changed (by
PARAM_SET).

{hw}

Firmware parameters (defaults of `protocol.PARAMS`; the heading loop's A, B, C follow from
`kp`, `ti`, `td` by eq. 10):

{fw}

## 3. A changed default: the effective wheelbase (E_b = {robot.wheelbase_ratio:g})

**What**: `RobotParams.wheelbase_ratio` (E_b = effective / nominal wheelbase) went from
{PREVIOUS_WHEELBASE_RATIO:g} to {robot.wheelbase_ratio:g} in `firmware_emulator/hardware/robot.py`;
nothing else in the error model changed.

**Why**: with E_b = {PREVIOUS_WHEELBASE_RATIO:g} an encoder-only turn on the spot erred by
{enc_before:+.2%} of the angle, less than a gyro turn's {gyr:+.2%} (the gyro's
{sf:.1%} scale-factor error), so the emulator claimed that the encoders turn *more* accurately
than the gyro - the opposite of the paper, and, more to the point, of the physics. 0.2 % was a
wheel-*diameter* figure ("a few tenths of a percent are typical" is Borenstein & Feng's figure
for unequal diameters). For the wheelbase, Borenstein & Feng (*Measurement and correction of
systematic odometry errors in mobile robots*, IEEE Trans. Robotics and Automation 12(6), 1996)
name the uncertainty about the **effective** wheelbase one of the two dominant systematic errors
of differential-drive robots, because rubber tyres touch the floor over a contact area, not at a
point. The magnitude follows from the geometry: a 20-40 mm wide tyre patch on a 0.40 m track
spans ±2.5-5 % of it, and in on-the-spot turns the patches and the two rear castors of Voyager
II scrub, resisting the rotation, so the body turns less than the encoders say (E_b > 1). 1 % is
a moderate value inside that span, and the order commonly quoted from Borenstein & Feng for
rubber-tyred robots (their ranking of the error as dominant is in the paper's abstract; the 1 %
figure itself could not be checked against their full text here). The gyro's scale factor stays
at {sf:.1%} (BRIEF: 0.1-1 % after a one-off bench calibration).

**Effect**: encoder-only turns now err by {enc_now:+.2%} of the angle against the gyro's
{gyr:+.2%}. The value was chosen from the physics above, not fitted to the paper: the paper
gives no turn numbers to fit ("there is also great improvement when using the angular rate
sensor"). Straight runs hardly change (the heading loop makes E_b irrelevant there). A
researcher can set any value with `--wheelbase-ratio`.
"""
    return Section(text)
