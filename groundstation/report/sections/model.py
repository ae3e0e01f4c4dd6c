"""Section: the emulator's parameters and their documented sources, and the changed default."""

from __future__ import annotations

from firmware_emulator.model_sources import gyro_defaults, robot_defaults, temperature_defaults
from groundstation.experiments.plan import CALIBRATE_S
from groundstation.report.markdown import table
from groundstation.report.sections.base import Context, Section
from groundstation.report.sources import firmware_parameters, format_value, hardware_sources

REST_QUANTUM_S = 10
"""firmware_emulator.device.REST_QUANTUM_S (not imported: the report loads no emulator)."""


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
    temp = temperature_defaults()
    text = f"""## 2. The emulator's error model

Generated from the hardware models' dataclasses (`firmware_emulator/hardware/*.py`): each
default is read from the code, and its source is the docstring text that documents it; a default
no source gives is marked ASSUMPTION there, with its range. Every run used these defaults; only
the firmware parameters named in a section were changed (by PARAM_SET) or, where a section says
so, one error-model option of the emulator.

{hw}

Firmware parameters (defaults of `protocol.PARAMS`; the heading loop's A, B, C follow from
`kp`, `ti`, `td` by eq. 10):

{fw}

## 3. What issue 15 changed in the model, and why

- **Gyro sensitivity per unit.** Each seeded unit's sensitivity is drawn inside the datasheet's
  limits ({(1 - gyro.sensitivity_tolerance) * 12.5:.2f} / 12.5 /
  {(1 + gyro.sensitivity_tolerance) * 12.5:.2f} mV/(deg/s), sigma
  {gyro.sensitivity_sigma:.2%}) instead of a fixed {0.3:.1f} % "from literature"; the firmware
  can now be told the scale (`gyro_scale`), and `groundstation calibrate scale` measures it
  (section 5 shows turns before and after).
- **Effective wheelbase** E_b = {robot.wheelbase_ratio:g}: declared an assumption with the range
  1.00-1.03 (it had been raised from 1.002 because the old value made encoder turns beat the
  gyro's: tuning); section 5 shows the turn verdict across the range.
- **Floor**: a seeded map fixed in space (std {robot.floor_sigma:g} of a wheel's ground speed,
  correlation length {robot.floor_length_m:g} m) instead of a disturbance correlated in time, so
  the encoder-only spread no longer grows with speed for no reason, and turns on the spot meet
  it too.
- **Warm-up** on by default ({temp.warmup_c:g} C with a {temp.warmup_tau_s:g} s time constant,
  an assumption with its range), read by the firmware on the ADS1256's second input from the
  gyro's TEMP pin and optionally compensated (`gyro_tc`).
- **Drift between moves** now evolves (it was put back to its calibration value at every move),
  counted in whole {REST_QUANTUM_S} s of rest so host latency cannot change a run.
- **Nonlinearity** ({gyro.nonlinearity_fs:.1%} of full scale) and **linear-acceleration
  sensitivity** ({gyro.g_sensitivity_dps_per_g:g} deg/s/g): the datasheet's figures.
- **Calibration time**: {CALIBRATE_S:g} s by default for every client (section 4a).
- **Turn feed-forward lead**: a firmware parameter (`turn_lead`), no longer a constant.
"""
    return Section(text)
