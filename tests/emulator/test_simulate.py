"""``simulate``: the JSON results and the paper's qualitative findings on the emulator.

The physical comparisons use a few seeds and compare means with wide margins: they assert what
the error model implies (a gyro removes the wheel-diameter curvature the encoders cannot see;
its remaining error grows with time, so slower runs deviate more), not the paper's numbers.
"""

from __future__ import annotations

import functools
import json
import statistics

import pytest

from firmware_emulator.config import EmulatorConfig
from firmware_emulator.simulate import (
    main,
    run_polygon,
    run_scale_calibration,
    run_straight,
    run_turn,
)

SEEDS = (0, 1, 2)


# Runs shared by two tests each are cached, and those tests share an xdist worker (one group):
# the 10 m straights at 0.48 m/s with the gyro, and each seed's scale calibration.
SAME_10M = pytest.mark.xdist_group("simulate-10m")
SAME_CALIBRATION = pytest.mark.xdist_group("simulate-calibrated")


@functools.cache
def _deviation_at_10m(speed: float, gyro: bool) -> float:
    runs = [run_straight(10.0, speed, gyro=gyro, seed=s) for s in SEEDS]
    return statistics.mean(abs(r["lateral_deviation_mm"][-1]) for r in runs)


def test_straight_result_shape_is_json() -> None:
    r = run_straight(3.4, 0.48, seed=4)
    json.dumps(r)
    assert r["kind"] == "straight" and r["marks_m"] == [1, 2, 3]
    assert len(r["lateral_deviation_mm"]) == 3
    assert set(r["final_pose"]) == {"x_m", "y_m", "theta_deg"}
    assert r["final_pose"]["x_m"] == pytest.approx(3.4, abs=0.02)
    assert set(r["heading_error_deg"]) == {"true", "estimated"}
    mr = r["move_result"]
    assert mr["result_name"] == "COMPLETED" and mr["distance_mm"] == pytest.approx(3400, abs=10)
    assert r["seed"] == 4 and r["gyro"] is True and r["params"]["gyro_enabled"] == 1
    assert r["duration_s"] > 3.4 / 0.48 and r["plant"]["robot"]["wheel_diameter_ratio"] > 0


@SAME_10M
@pytest.mark.slow
def test_without_the_gyro_the_straight_run_curves_away() -> None:
    with_gyro = _deviation_at_10m(0.48, True)
    without = _deviation_at_10m(0.48, False)
    assert with_gyro < without / 3
    # encoders cannot see unequal wheel diameters: about (E_d - 1)/b per metre -> ~0.4 m
    assert 200 < without < 700


@SAME_10M
@pytest.mark.slow
def test_with_the_gyro_slower_runs_deviate_more() -> None:
    # the residual gyro bias acts over the run's duration, three times longer at 0.16 m/s
    assert _deviation_at_10m(0.16, True) > _deviation_at_10m(0.48, True)


@functools.cache
def _calibrated(seed: int) -> EmulatorConfig:
    """The default model with this unit's gyro scale calibrated (two full turns, the
    emulator's truth answering, as ``groundstation calibrate scale --truth`` does)."""
    return EmulatorConfig(params={"gyro_scale": _scale_run(seed)["gyro_scale_ppm"]})


@functools.cache
def _scale_run(seed: int) -> dict:
    return run_scale_calibration(2, seed=seed)


@SAME_CALIBRATION
@pytest.mark.slow
def test_scale_calibration_leaves_a_fraction_of_a_percent() -> None:
    for seed in SEEDS:
        cal = _scale_run(seed)
        # the ideal scale is 1 / the unit's sensitivity ratio (drawn within +-10 %); what is
        # left is the turn tolerance (0.25 deg) and the floor's scrub over 720 deg, < 0.5 %
        ideal = 1e6 / cal["unit_scale_truth"]
        assert cal["gyro_scale_ppm"] == pytest.approx(ideal, rel=0.005)


@SAME_CALIBRATION
@pytest.mark.slow
def test_turns_with_a_calibrated_gyro_beat_the_encoders_at_the_default_model() -> None:
    """Default model (E_b and the floor's scrub as documented): a scale-calibrated gyro errs by
    its residual scale (< 0.5 %) plus the tolerance; the encoders by 1 - 1/E_b (1 %) plus the
    scrub, so at the default E_b = 1.01 the gyro's mean error is at most half theirs."""
    errors: dict[bool, list[float]] = {True: [], False: []}
    for seed in SEEDS:
        cfg = _calibrated(seed)
        for a in (90, 180, 360):
            errors[True].append(abs(run_turn(a, 0.32, seed=seed, config=cfg)["angle_error_deg"]))
            errors[False].append(abs(run_turn(a, 0.32, gyro=False, seed=seed)["angle_error_deg"]))
    assert statistics.mean(errors[True]) < statistics.mean(errors[False]) / 2
    r = run_turn(90, 0.32, seed=1, config=_calibrated(1))
    json.dumps(r)
    assert r["commanded_angle_deg"] == 90 and r["actual_angle_deg"] == pytest.approx(90, abs=0.7)
    assert abs(r["estimated_angle_deg"] - 90) <= 0.25  # within turn_tolerance


@SAME_CALIBRATION
@pytest.mark.slow
def test_polygon_closure_gap_is_smaller_with_closure() -> None:
    """Default model, calibrated scale: closure (eq. 17) removes the controller's residual
    heading errors as the gyro sees them, so the end heading error shrinks with it."""
    closed, plain = [], []
    for seed in SEEDS:
        cfg = _calibrated(seed)
        closed.append(run_polygon(4, 1.0, 0.32, True, seed=seed, config=cfg)["closure_gap"])
        plain.append(run_polygon(4, 1.0, 0.32, False, seed=seed, config=cfg)["closure_gap"])
    assert statistics.mean(abs(g["heading_deg"]) for g in closed) < \
        statistics.mean(abs(g["heading_deg"]) for g in plain)


def test_polygon_result_shape() -> None:
    r = run_polygon(3, 0.5, 0.32, closure=True, clockwise=True, seed=2)
    json.dumps(r)
    assert r["sides"] == 3 and r["clockwise"] is True
    assert set(r["closure_gap"]) == {"position_mm", "x_mm", "y_mm", "heading_deg"}
    track = r["track"]
    assert 10 < len(track) <= 402 and track[0] == [0.0, 0.0]
    assert min(p[1] for p in track) < -0.3  # clockwise: the triangle lies to the right
    assert r["move_result"]["segments_done"] == 6


@pytest.mark.slow
def test_cli_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["straight", "--distance", "2", "--speed", "0.48", "--json", "--seed", "3",
                 "--wheel-ratio", "1.01", "--no-gyro"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["kind"] == "straight" and r["seed"] == 3 and r["gyro"] is False
    assert r["plant"]["robot"]["wheel_diameter_ratio"] == 1.01
    assert len(r["lateral_deviation_mm"]) == 2
    assert main(["turn", "--angle", "45", "--runs", "2", "--json"]) == 0
    runs = json.loads(capsys.readouterr().out)["runs"]
    assert [x["seed"] for x in runs] == [0, 1]
    assert main(["polygon", "--sides", "3", "--side", "0.3", "--no-closure"]) == 0
    assert "closure=False" in capsys.readouterr().out
