"""Section: reproducibility and completeness checks, and the limits of the comparison."""

from __future__ import annotations

from firmware_emulator.model_sources import robot_defaults
from groundstation.report.markdown import Claim, table
from groundstation.report.sections.base import Context, Section
from protocol import PARAMS_BY_NAME


def render(ctx: Context) -> Section:
    rep = ctx.rep
    det = rep.determinism
    if det is None:
        det_text = "The determinism check did not run."
    elif det.identical:
        det_text = (f"the same short job (a straight run and a turn with the gyro, {det.runs} "
                    "moves) ran twice at the same time, the two copies sharing the CPU: all "
                    f"{det.exact_values} values from TELEMETRY, MOVE_RESULT and the resting true "
                    "poses were bit-identical, and the metre marks interpolated between 50 Hz "
                    "SIM_TRUTH samples (sent every other period, so their phase follows the "
                    "period the command arrived in) agreed within "
                    f"{det.max_sampled_difference * 1e6:.1f} µm.")
    else:
        det_text = ("The same short job run twice at once gave DIFFERENT results: "
                    + "; ".join(det.differences[:5]))
    rows = [r for r in rep.records if r.control]
    got = sum(r.control["telemetry_rows"] for r in rows)
    want = sum(r.control["telemetry_expected"] for r in rows)
    sends = [r.report.get("sends", 1) for r in rep.records]
    repeated = len({r.job for r in rep.records if r.link.get("attempts", 1) > 1})
    lossy = sum(1 for r in rep.records if r.link.get("lost"))
    retrans = sum(max(0, s - 1) for s in sends)
    bad = [r for r in rep.records if not r.ok]
    accel = PARAMS_BY_NAME["max_accel"].default / 1e3
    grip = min(robot_defaults().traction_limits_m_s2)
    text = f"""## 9. Reproducibility, completeness and limits

- **Determinism**: {det_text}
- **Telemetry**: {int(got)} TELEMETRY frames received for the {int(want)} servo periods the moves
  lasted ({got / want:.2%}), so the chatter statistics rest on every period.
- **Commands**: {len(sends)} moves, {retrans} retransmission(s); {len(bad)} move(s) did not
  complete.
- **Link**: {repeated} job(s) were repeated from a fresh boot because their link lost a frame (a
  host starved of CPU for 1 s counts as gone, SPEC §7, and the emulator may then drop frames);
  {lossy} run(s) in the report still saw a loss.
- **Failed jobs**: {len(rep.failures)}{"" if not rep.failures else ": " + "; ".join(rep.failures)}.

What this comparison can and cannot say: the emulator's error model is built from datasheets and
the literature (section 2), not fitted to the paper, so agreement in *kind* (the gyro holds the
line, slower runs deviate more, turns and closed polygons are better with the gyro) is the test,
and agreement in *size* is a property of the chosen parameters - above all the gyro's noise and the
calibration time, which the paper does not give. The paper marked the floor beside the right wheel;
here the deviation is that of the axle's midpoint (they differ by the heading error times half the
wheelbase). The paper's slip at a fast start is modelled but does
not occur at these accelerations (max_accel {accel:g} m/s², traction limit about {grip:.1f} m/s²).
Every number above is in `runs.csv`, one row per run.
"""
    claims = []
    if det is not None:
        claims.append(Claim("determinism", "(SITL acceptance test: same seed, same result)",
                            "identical" if det.identical else "different", det.identical))
    return Section(text, claims)


def claims_table(claims: list[Claim]) -> str:
    return table(("result", "the paper", "this reproduction", "verdict"),
                 ((c.topic, c.paper, c.ours, c.verdict) for c in claims), "llll")
