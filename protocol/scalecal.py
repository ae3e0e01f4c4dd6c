"""The gyro scale calibration's arithmetic (shared by the ground station and ``simulate``).

The robot turns N full turns on the spot by its gyro; it believes it turned ``estimated_deg``
(MOVE_RESULT's yaw, within the turn tolerance of N x 360). Somebody (the operator with a mark
on the floor, or the emulator's ground truth) says how far its heading ended from the start
heading, ``end_error_deg`` (counter-clockwise positive, within +-180). The true turn is then
``N x 360 + end_error_deg`` (with the turn's sign), and the scale that would have made the
gyro agree is the old one times true / estimated. N is bounded so that the error cannot wrap:
with the datasheet's +-10 % sensitivity limits, N x 360 x 10 % < 180 deg for N <= 4.
"""

from __future__ import annotations

from protocol.params import PARAMS

__all__ = ["MAX_TURNS", "ScaleCalibrationError", "new_gyro_scale_ppm"]

MAX_TURNS = 4
"""Most full turns a scale calibration may use (a 10 % error over 5 turns would wrap)."""

_SCALE = next(p for p in PARAMS if p.name == "gyro_scale")


class ScaleCalibrationError(ValueError):
    """The inputs cannot give a scale (no turn, error out of range, result out of range)."""


def new_gyro_scale_ppm(old_ppm: int, turns: int, estimated_deg: float,
                       end_error_deg: float) -> int:
    """The ``gyro_scale`` (ppm) that makes the gyro's estimate of the turn the true one.

    ``turns``: signed number of full turns commanded (positive counter-clockwise).
    """
    if turns == 0 or abs(turns) > MAX_TURNS:
        raise ScaleCalibrationError(f"turns must be 1..{MAX_TURNS} full turns either way, "
                                    f"got {turns}")
    if not -180.0 < end_error_deg <= 180.0:
        raise ScaleCalibrationError(f"end heading error {end_error_deg} deg: give it within "
                                    "-180..180 deg (counter-clockwise positive)")
    true_deg = 360.0 * turns + end_error_deg
    if estimated_deg == 0.0 or true_deg * estimated_deg <= 0.0:
        raise ScaleCalibrationError(f"the gyro estimated {estimated_deg} deg for a turn of "
                                    f"{true_deg} deg: not a usable turn")
    ppm = round(old_ppm * true_deg / estimated_deg)
    if not _SCALE.min <= ppm <= _SCALE.max:
        raise ScaleCalibrationError(f"the scale would be {ppm / 1e6:.4f}, outside "
                                    f"{_SCALE.min / 1e6:g}..{_SCALE.max / 1e6:g}: is the "
                                    "error right?")
    return ppm
