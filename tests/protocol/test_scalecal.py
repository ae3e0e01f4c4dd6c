"""The scale calibration's arithmetic: true turn over estimated turn, refusals in user units."""

from __future__ import annotations

import pytest

from protocol.scalecal import ScaleCalibrationError, new_gyro_scale_ppm


def test_scale_is_true_over_estimated() -> None:
    # the gyro said 720 deg, the robot really turned 2 turns less 7.2 deg: 1 % too much
    assert new_gyro_scale_ppm(1_000_000, 2, 720.0, -7.2) == 990_000
    # clockwise turns: the sign cancels
    assert new_gyro_scale_ppm(1_000_000, -2, -720.0, 7.2) == 990_000
    # a second calibration refines the first
    assert new_gyro_scale_ppm(990_000, 1, 360.0, 3.6) == 999_900


@pytest.mark.parametrize(("turns", "est", "err", "text"), [
    (0, 360.0, 0.0, "turns must be"),
    (5, 1800.0, 0.0, "turns must be"),
    (2, 720.0, 181.0, "within -180..180"),
    (2, -720.0, 0.0, "not a usable turn"),
    (1, 360.0, 150.0, "outside 0.8..1.25"),
])
def test_bad_inputs_are_refused_with_the_reason(turns: int, est: float, err: float,
                                                text: str) -> None:
    with pytest.raises(ScaleCalibrationError, match=text):
        new_gyro_scale_ppm(1_000_000, turns, est, err)
