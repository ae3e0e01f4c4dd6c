"""Heading-loop statistics from TELEMETRY recorded through the link (dead zone and gains).

What the dead zone buys is fewer corrections: inside ``|e| <= eps`` the incremental PID holds
its output (eq. 14), so the differential speed du (``pid_output_um_s``) changes less often and
the wheel commands reverse their correction less often. The price is a heading that may wander
within +-eps, i.e. more lateral deviation. Per run:

- ``dead_zone_fraction``: share of servo periods with flag IN_DEAD_ZONE;
- ``du_changes_per_m``: periods in which du changed, per metre travelled;
- ``du_reversals_per_m``: sign changes of the correction (of du(k) - du(k-1), zeros skipped)
  per metre: the wheel commands' left/right corrections swapping over, i.e. chatter;
- ``du_step_rms_mm_s``: RMS of du(k) - du(k-1) over all periods;
- ``heading_error_rms_deg``: RMS of the loop's own error e(k) (``pid_error_mdeg``);
- ``telemetry_rows`` / ``telemetry_expected``: frames received against the periods the move
  lasted (100 Hz), to show the statistics rest on every period.
"""

from __future__ import annotations

import numpy as np

from protocol import StatusFlags, u32_diff


def control_stats(rows: np.ndarray, distance_m: float) -> dict[str, float]:
    """Statistics of one move's TELEMETRY rows (structured array, see ``Store.telemetry``)."""
    du = rows["pid_output_um_s"].astype(np.float64)
    step = np.diff(du)
    nonzero = step[step != 0.0]
    signs = np.sign(nonzero)
    reversals = int(np.count_nonzero(signs[1:] != signs[:-1])) if signs.size > 1 else 0
    per_m = 1.0 / distance_m if distance_m > 0.05 else float("nan")  # turns: not per metre
    t = rows["time_ms"].astype(np.int64)
    span = u32_diff(int(t[-1]), int(t[0])) if t.size else 0
    err = rows["pid_error_mdeg"].astype(np.float64) / 1e3
    in_dz = (rows["flags"] & int(StatusFlags.IN_DEAD_ZONE)) != 0
    return {
        "periods": float(rows.size),
        "dead_zone_fraction": float(np.mean(in_dz)) if rows.size else float("nan"),
        "du_changes": float(nonzero.size),
        "du_changes_per_m": nonzero.size * per_m,
        "du_reversals": float(reversals),
        "du_reversals_per_m": reversals * per_m,
        "du_step_rms_mm_s": float(np.sqrt(np.mean(step**2))) / 1e3 if step.size else 0.0,
        "du_max_abs_mm_s": float(np.max(np.abs(du))) / 1e3 if du.size else 0.0,
        "heading_error_rms_deg": float(np.sqrt(np.mean(err**2))) if err.size else 0.0,
        "telemetry_rows": float(rows.size),
        "telemetry_expected": float(span // 10 + 1) if t.size else 0.0,
    }
