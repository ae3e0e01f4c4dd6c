"""ADXRS150 model: transfer, rails, filtered noise, block invariance, reseeding."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_emulator.hardware import FirstOrderBlock, Gyro, GyroParams, HeldGaussMarkov

DEG = math.pi / 180.0


def make(params: GyroParams, seed: int = 1) -> Gyro:
    unit, proc = np.random.default_rng([seed, 0]), np.random.default_rng([seed, 1])
    return Gyro(params, unit_rng=unit, process_rng=proc)


def run_blocks(gyro: Gyro, rate: np.ndarray, sizes: list[int], temp: float = 25.0) -> np.ndarray:
    out, pos = [], 0
    for n in sizes:
        out.append(gyro.step(rate[pos : pos + n], temp))
        pos += n
    assert pos == rate.shape[0]
    return np.concatenate(out)


def test_null_and_sensitivity_at_constant_rate() -> None:
    g = make(GyroParams.ideal())
    assert np.all(g.step(np.zeros(100)) == pytest.approx(2.50, abs=1e-12))
    v = np.concatenate([g.step(np.full(100, 30.0 * DEG)) for _ in range(20)])
    # 12.5 mV/(deg/s) at unity DC gain once the 40 Hz filter has settled (4 ms time constant)
    assert v[-100:].mean() == pytest.approx(2.50 + 30.0 * 0.0125, abs=1e-9)
    g2 = make(GyroParams.ideal(scale_factor_error=0.01))
    g2.step(np.full(100, -40.0 * DEG))
    v2 = np.concatenate([g2.step(np.full(100, -40.0 * DEG)) for _ in range(10)])
    assert v2[-100:].mean() == pytest.approx(2.50 - 40.0 * 0.0125 * 1.01, abs=1e-9)


def test_lowpass_matches_tick_by_tick_recursion() -> None:
    p = GyroParams.ideal()
    g = make(p)
    rng = np.random.default_rng(7)
    rate = np.repeat(rng.uniform(-1.0, 1.0, 30), 37)  # steps every 3.7 ms
    got = run_blocks(g, rate, [100] * 11 + [10])
    a = p.lowpass_pole
    x = 2.5 + 0.0125 * rate / DEG
    ref, y = np.empty_like(x), x[0]
    for k, xk in enumerate(x):
        y = a * y + (1.0 - a) * xk
        ref[k] = y
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    # -3 dB at 40 Hz: the pole is the exact discretisation of 1 / (1 + s / (2 pi 40))
    assert a == pytest.approx(math.exp(-2 * math.pi * 40 * 1e-4))


def test_output_clips_at_the_rails() -> None:
    p = GyroParams.ideal()
    g = make(p)
    assert p.rate_range_dps == pytest.approx((-200.0, 200.0))
    hi = np.concatenate([g.step(np.full(100, 250.0 * DEG)) for _ in range(5)])
    assert hi.max() == 5.0 and hi[-1] == 5.0
    lo = np.concatenate([g.step(np.full(100, -250.0 * DEG)) for _ in range(5)])
    assert lo.min() == 0.0 and lo[-1] == 0.0
    inside = g.step(np.full(100, 150.0 * DEG))  # the specified range stays linear
    assert inside.max() < 5.0


def test_filtered_noise_rms_and_servo_average() -> None:
    p = GyroParams.ideal(noise_density_dps_rt_hz=0.05)
    g = make(p, seed=11)
    blocks = np.stack([g.step(np.zeros(100)) for _ in range(10000)])  # 100 s
    rate_noise = (blocks - 2.5) / 0.0125  # deg/s
    expected = 0.05 * math.sqrt(math.pi / 2.0 * 40.0)  # density * sqrt(noise bandwidth)
    assert p.filtered_noise_std_dps == pytest.approx(expected, rel=2e-3)
    assert rate_noise.std() == pytest.approx(expected, rel=0.03)
    # 100-sample means keep the correlated noise: theory for a stationary AR(1) of pole a
    a = p.lowpass_pole
    lags = np.abs(np.subtract.outer(np.arange(100), np.arange(100)))
    mean_std = expected * math.sqrt((a**lags).sum()) / 100.0
    means = rate_noise.mean(axis=1)
    assert means.std() == pytest.approx(mean_std, rel=0.05)
    # ... and far more than white noise averaged tenfold would leave
    assert means.std() > 3.0 * expected / 10.0


def test_block_split_invariance_noise_off_and_on() -> None:
    rng = np.random.default_rng(3)
    rate = np.cumsum(rng.normal(0, 0.01, 600))
    for params in (GyroParams.ideal(), GyroParams()):
        whole = run_blocks(make(params, 5), rate, [100] * 6)
        split = run_blocks(make(params, 5), rate, [50] * 12)
        odd = run_blocks(make(params, 5), rate, [33, 67, 1, 99, 250, 150])
        np.testing.assert_allclose(split, whole, rtol=0, atol=1e-12)
        np.testing.assert_allclose(odd, whole, rtol=0, atol=1e-12)


def test_same_seed_identical_different_seed_differs() -> None:
    rate = np.full(100, 0.1)
    a = make(GyroParams(), 9).step(rate)
    b = make(GyroParams(), 9).step(rate)
    c = make(GyroParams(), 10).step(rate)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_reseed_makes_output_independent_of_history() -> None:
    p = GyroParams()
    g1, g2 = make(p, 4), make(p, 4)
    for _ in range(37):
        g1.step(np.zeros(100))
    g1.step(np.zeros(55))
    for _ in range(91):
        g2.step(np.zeros(100))
    bias = g1.turn_on_bias_dps
    g1.reseed(np.random.default_rng([4, 2]))
    g2.reseed(np.random.default_rng([4, 2]))
    assert g1.turn_on_bias_dps == g2.turn_on_bias_dps == bias  # the unit's own, kept
    assert g1.drift_dps == g2.drift_dps
    rate = np.sin(np.arange(3000) * 1e-3)
    out1 = run_blocks(g1, rate, [100] * 30)
    out2 = run_blocks(g2, rate, [100] * 30)
    assert np.array_equal(out1, out2)


def test_reseed_keep_drift_and_set_it() -> None:
    g = make(GyroParams(drift_sigma_dps=0.05), 8)
    before = g.drift_dps
    g.reseed(np.random.default_rng(99), redraw_drift=False)
    assert g.drift_dps == before
    g.reseed(np.random.default_rng(99))
    assert g.drift_dps != before
    # a kept (restored) drift with a restarted grid is idle-time independent as well
    g1, g2 = make(GyroParams(), 6), make(GyroParams(), 6)
    g1.step(np.zeros(40))
    g2.step(np.zeros(100))
    for g in (g1, g2):
        g.reseed(np.random.default_rng(3), redraw_drift=False)
        g.set_drift_dps(0.01)
    out1 = np.concatenate([g1.step(np.zeros(100)) for _ in range(5)])
    out2 = np.concatenate([g2.step(np.zeros(100)) for _ in range(5)])
    assert np.array_equal(out1, out2)
    assert g1.drift_dps == g2.drift_dps != 0.01  # it moved on from the restored value


def test_temperature_slope_and_ground_truth_bias() -> None:
    p = GyroParams.ideal(temp_slope_dps_per_c=0.1, turn_on_bias_sigma_dps=0.5)
    g = make(p, 21)
    v = np.concatenate([g.step(np.zeros(100), 35.0) for _ in range(3)])
    expected_bias = g.turn_on_bias_dps + 1.0
    assert g.true_bias_dps == pytest.approx(expected_bias)
    assert g.true_bias_rad_s == pytest.approx(expected_bias * DEG)
    assert (v[-1] - 2.5) / 0.0125 == pytest.approx(expected_bias, abs=1e-9)
    ramp = np.linspace(25.0, 26.0, 100)  # per-tick temperatures are accepted too
    g.step(np.zeros(100), ramp)
    assert g.true_bias_dps == pytest.approx(g.turn_on_bias_dps + 0.1)


def test_calibration_at_rest_recovers_the_bias() -> None:
    g = make(GyroParams(), 31)
    v = np.concatenate([g.step(np.zeros(100)) for _ in range(2000)])  # 20 s at rest
    est = ((v - 2.5) / 0.0125).mean()
    assert est == pytest.approx(g.true_bias_dps, abs=0.02)


def test_drift_is_gauss_markov_with_the_configured_sigma() -> None:
    proc = HeldGaussMarkov(sigma=0.02, tau_s=2000.0, hold_ticks=100, tick_s=1e-4)
    rng = np.random.default_rng(5)
    samples = []
    for _ in range(400):
        proc.redraw(rng)
        samples.append(proc.value)
    assert np.std(samples) == pytest.approx(0.02, rel=0.15)
    # knot values are identical for any cut of time into blocks
    a = HeldGaussMarkov(1.0, 0.5, 100, 1e-4)
    b = HeldGaussMarkov(1.0, 0.5, 100, 1e-4)
    ra, rb = np.random.default_rng(1), np.random.default_rng(1)
    va = np.concatenate([np.broadcast_to(a.block(t, 100, ra), 100) for t in range(0, 2000, 100)])
    vb, t = [], 0
    for n in (30, 170, 5, 95, 700, 1000):
        vb.append(np.broadcast_to(b.block(t, n, rb), n))
        t += n
    assert np.array_equal(va, np.concatenate(vb))


def test_first_order_block_long_blocks_are_chunked() -> None:
    f = FirstOrderBlock(0.99, 0.01)
    x = np.random.default_rng(0).normal(size=1234)
    y = f.run(x, 0.3)
    ref, s = np.empty_like(x), 0.3
    for k, xk in enumerate(x):
        s = 0.99 * s + 0.01 * xk
        ref[k] = s
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-12)
    assert f.final(x, 0.3) == pytest.approx(ref[-1], abs=1e-12)


def _settled_dps(g: Gyro, rate_dps: float, accel: np.ndarray | None = None) -> float:
    """Output (deg/s at the typical sensitivity) after the filter settled at a steady input."""
    r = np.full(100, rate_dps * DEG)
    for _ in range(20):
        v = g.step(r, 25.0, accel)
    return float((v[-1] - 2.5) / 0.0125)


def test_nonlinearity_is_the_datasheet_fraction_of_full_scale() -> None:
    g = make(GyroParams.ideal(nonlinearity_fs=0.001))
    rates = np.linspace(-150.0, 150.0, 151)
    out = np.array([_settled_dps(g, r) for r in rates])
    slope, icpt = np.polyfit(rates, out, 1)
    # 0.1 % of 150 deg/s from the (least-squares) best-fit line, at most, and reached (the
    # cubic is scaled on the continuous fit; a sampled fit differs by about 1 %)
    assert np.max(np.abs(out - (slope * rates + icpt))) == pytest.approx(0.15, rel=0.02)


def test_linear_acceleration_sensitivity_is_0_2_dps_per_g() -> None:
    g = make(GyroParams.ideal(g_sensitivity_dps_per_g=0.2))
    one_g = 9.80665
    fwd = _settled_dps(g, 0.0, np.array([[one_g] * 100, [0.0] * 100]))
    lat = _settled_dps(g, 0.0, np.array([[0.0] * 100, [one_g] * 100]))
    assert math.hypot(fwd, lat) == pytest.approx(0.2, rel=1e-6)  # any horizontal direction
