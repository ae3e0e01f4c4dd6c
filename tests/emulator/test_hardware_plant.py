"""The composed plant: what the firmware sees, determinism, epochs, ground truth."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from firmware_emulator.hardware import (
    GyroParams,
    Plant,
    PlantParams,
    RobotParams,
    TemperatureParams,
    epoch_rng,
)


def drive(plant: Plant, blocks: int, left: int = 480, right: int = 480) -> list:
    plant.command_wheels(left, right)
    return [plant.step() for _ in range(blocks)]


def test_block_contents_and_types() -> None:
    plant = Plant()
    blk = plant.step()
    assert blk.n == 100 and blk.start_tick == 0 and blk.end_tick == 100 == plant.tick
    assert blk.adc_counts.dtype == np.int32 and blk.adc_counts.shape == (100,)
    assert blk.gyro_v.shape == (100,) and blk.truth.yaw_rate_rad_s.shape == (100,)
    assert blk.encoder_counts == (0, 0) and blk.measured_speed_mm_s == (0, 0)
    # the firmware's 100-sample sum fits int32 and averages to null + bias
    total = int(blk.adc_counts.astype(np.int64).sum())
    assert 0 < total < 2**31
    rate_dps = (total / 100 / 20971.52) - 2.5 / 0.0125
    assert abs(rate_dps - math.degrees(blk.gyro_bias_rad_s)) < 1.5  # noise of one average


def test_same_seed_gives_identical_runs() -> None:
    a, b, c = Plant(PlantParams(seed=4)), Plant(PlantParams(seed=4)), Plant(PlantParams(seed=5))
    ra, rb, rc = drive(a, 300), drive(b, 300), drive(c, 300)
    for x, y in zip(ra, rb, strict=True):
        assert np.array_equal(x.adc_counts, y.adc_counts)
        assert x.encoder_counts == y.encoder_counts
    assert a.truth == b.truth
    assert not np.array_equal(ra[-1].adc_counts, rc[-1].adc_counts)
    assert a.gyro.turn_on_bias_dps != c.gyro.turn_on_bias_dps


def test_epoch_results_do_not_depend_on_idle_time() -> None:
    p = PlantParams(seed=7)
    a, b = Plant(p), Plant(p)
    for _ in range(37):
        a.step()
    a.step(55)  # idle not even a whole number of servo periods
    for _ in range(91):
        b.step()
    for plant in (a, b):
        plant.new_epoch(epoch_rng(7, 1))
        # the board warms up in absolute time: an epoch is idle-independent once the thermal
        # clock is put where the device's rule puts it (the same for both here)
        plant.set_thermal_tick(20_000)
    runs = []
    for plant in (a, b):
        start = plant.tick
        plant.command_wheels(320, 330)
        blocks = [plant.step() for _ in range(400)]
        plant.command_wheels(0, 0)
        blocks += [plant.step() for _ in range(150)]
        runs.append((start, blocks, plant.truth))
    (_, ba, ta), (_, bb, tb) = runs
    for x, y in zip(ba, bb, strict=True):
        assert np.array_equal(x.adc_counts, y.adc_counts)
        assert x.encoder_counts == y.encoder_counts
        assert x.measured_speed_mm_s == y.measured_speed_mm_s
    assert (ta.x_m, ta.y_m, ta.theta_rad) == (tb.x_m, tb.y_m, tb.theta_rad)
    assert ta.gyro_bias_rad_s == tb.gyro_bias_rad_s


def test_block_split_invariance_of_the_plant() -> None:
    a, b = Plant(PlantParams(seed=2)), Plant(PlantParams(seed=2))
    a.command_wheels(400, 410)
    b.command_wheels(400, 410)
    ca = np.concatenate([a.step().adc_counts for _ in range(50)])
    cb = np.concatenate([b.step(n).adc_counts for n in [50] * 20 + [33, 67] + [100] * 39])
    assert np.abs(ca.astype(np.int64) - cb).max() <= 1  # rounding of a code at most
    assert np.mean(ca != cb) < 1e-3
    assert a.truth.x_m == pytest.approx(b.truth.x_m, abs=1e-12)
    assert a.truth.theta_rad == pytest.approx(b.truth.theta_rad, abs=1e-12)
    assert a.motor.encoder_counts() == b.motor.encoder_counts()


def test_open_loop_straight_run_drifts_left_with_default_wheels() -> None:
    plant = Plant(PlantParams(seed=1))
    blocks = drive(plant, 2100)  # 21 s at 0.48 m/s, about 10 m
    t = plant.truth
    assert 9.5 < t.x_m < 10.5
    # E_d ~ 1.0032 (right wheel larger): curvature ~ (E_d - 1) / b to the left
    assert 0.2 < t.y_m < 0.7 and t.theta_rad > 0
    left, right = blocks[-1].encoder_counts
    assert abs(left - right) <= 25  # equal wheel rates: the encoders do not see the curve
    assert blocks[-1].measured_speed_mm_s == pytest.approx((480, 480), abs=3)


def test_encoders_lie_about_distance_with_unequal_wheels() -> None:
    p = PlantParams.ideal(robot=RobotParams.ideal(wheel_diameter_ratio=1.01))
    plant = Plant(p)
    drive(plant, 500)
    left, right = plant.motor.encoder_counts()
    assert left == right  # same wheel angles ...
    g_left, g_right = plant.truth.ground_left_m_s, plant.truth.ground_right_m_s
    assert g_right / g_left == pytest.approx(1.01)  # ... different ground speeds


def test_gyro_sees_the_true_yaw_rate() -> None:
    p = PlantParams.ideal()
    plant = Plant(p)
    blocks = drive(plant, 300, 300, 400)  # turning left
    last = blocks[-1]
    rate = last.truth.yaw_rate_rad_s.mean()
    assert rate == pytest.approx(0.1 / 0.4, rel=1e-6)
    dps = (last.adc_counts.mean() / 20971.52) - 200.0
    assert dps == pytest.approx(math.degrees(rate), abs=0.01)
    assert plant.truth.yaw_rate_rad_s == pytest.approx(0.25, rel=1e-6)


def test_emergency_cut_through_the_plant() -> None:
    plant = Plant()
    drive(plant, 200)
    plant.command_wheels(800, 800)
    plant.emergency_cut()
    for _ in range(200):
        plant.step()
    t = plant.truth
    assert plant.motor.at_rest and t.speed_m_s == 0.0 and t.yaw_rate_rad_s == 0.0
    x = t.x_m
    plant.step()
    assert plant.truth.x_m == x


def test_temperature_ramp_moves_the_bias() -> None:
    gyro = dataclasses.replace(GyroParams(), temp_slope_dps_per_c=0.05)
    temperature = TemperatureParams(ramp_c_per_s=0.5, warmup_c=0.0)
    plant = Plant(PlantParams(gyro=gyro, temperature=temperature))
    b0 = plant.truth.gyro_bias_rad_s
    for _ in range(1000):  # 10 s: +5 C
        plant.step()
    assert plant.truth.temperature_c == pytest.approx(30.0, abs=0.01)
    assert math.degrees(plant.truth.gyro_bias_rad_s - b0) == pytest.approx(0.25, abs=0.05)


def test_reset_pose_and_mismatched_ticks() -> None:
    plant = Plant()
    drive(plant, 100)
    plant.reset_pose()
    assert plant.truth[:3] == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        PlantParams(gyro=GyroParams(tick_s=50e-6))


def test_warm_up_follows_its_time_constant_and_the_temp_pin_reads_it() -> None:
    p = PlantParams(seed=3)
    plant = Plant(p)
    plant.set_thermal_tick(int(p.temperature.warmup_tau_s / 1e-4))  # one time constant in
    blk = plant.step()
    rise = p.temperature.warmup_c * (1.0 - math.exp(-1.0))
    assert plant.truth.temperature_c == pytest.approx(p.temperature.initial_c + rise, abs=1e-3)
    # TEMP pin: 2.50 V at 298 K, 8.4 mV/K, through the ADS1256 (1677721.6 codes/V at PGA 1)
    volts = 2.50 + 0.0084 * (plant.truth.temperature_c + 273.15 - 298.0)
    assert blk.temp_counts == pytest.approx(volts * 1677721.6, abs=60)  # 10 uV noise: 17 codes


def test_unit_sensitivity_is_drawn_inside_the_datasheet_limits() -> None:
    ratios = [Plant(PlantParams(seed=s)).gyro.true_scale_factor for s in range(200)]
    assert all(0.9 <= r <= 1.1 for r in ratios)  # 11.25 .. 13.75 mV/(deg/s)
    # limits as +-3 sigma: the spread of 200 units is 3.3 % to within its sampling error
    assert float(np.std(ratios)) == pytest.approx(0.1 / 3, rel=0.2)
