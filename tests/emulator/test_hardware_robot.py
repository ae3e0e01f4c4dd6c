"""Differential-drive body: REP-103 signs, exact arc integration, wheel errors, slip, rest."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_emulator.hardware import Robot, RobotParams
from firmware_emulator.hardware.robot import _rate_limit

R, B, DT = 0.075, 0.40, 1e-4


def body(params: RobotParams, seed: int = 0) -> Robot:
    return Robot(params, rng=np.random.default_rng(seed))


def omegas(v: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wheel angular speeds giving forward speed v and yaw rate w on the ideal body."""
    return (v - w * B / 2) / R, (v + w * B / 2) / R


def fine_reference(v: np.ndarray, w: np.ndarray, sub: int = 200) -> tuple[float, float, float]:
    """Midpoint integration with ``sub`` sub-steps per tick (independent of the arc formula)."""
    h = DT / sub
    vf, wf = np.repeat(v, sub), np.repeat(w, sub)
    theta0 = np.concatenate(([0.0], np.cumsum(wf * h)[:-1]))
    mid = theta0 + wf * h / 2
    return (
        float(np.sum(vf * h * np.cos(mid))),
        float(np.sum(vf * h * np.sin(mid))),
        float(np.sum(wf * h)),
    )


def run(robot: Robot, left: np.ndarray, right: np.ndarray, sizes: list[int]) -> list:
    out, pos = [], 0
    for n in sizes:
        out.append(robot.step(left[pos : pos + n], right[pos : pos + n]))
        pos += n
    assert pos == left.shape[0]
    return out


@pytest.mark.parametrize("w_max", [1.5, 30.0, 100.0])  # the three chord-factor branches
def test_exact_arc_matches_a_fine_reference(w_max: float) -> None:
    rng = np.random.default_rng(int(w_max))
    n = 2000
    v = 0.5 + 0.3 * np.sin(np.arange(n) / 150.0)
    w = w_max * np.sin(np.arange(n) / 90.0 + rng.uniform(0, 6))
    robot = body(RobotParams.ideal())
    left, right = omegas(v, w)
    run(robot, left, right, [100] * 20)
    x, y, theta = robot.pose
    xr, yr, tr = fine_reference(v, w)
    assert theta == pytest.approx(tr, abs=1e-12)
    assert math.hypot(x - xr, y - yr) < 1e-11
    # the plain midpoint rule (what the chord factor corrects) is measurably worse at speed
    if w_max >= 30.0:
        th = np.concatenate(([0.0], np.cumsum(w * DT)[:-1]))
        xm = float(np.sum(v * DT * np.cos(th + w * DT / 2)))
        assert abs(xm - xr) > 100 * abs(x - xr)


def test_rep103_right_wheel_faster_turns_left() -> None:
    robot = body(RobotParams.ideal())
    blk = robot.step(np.full(100, 3.0), np.full(100, 3.2))
    assert blk.yaw_rate_rad_s[0] == pytest.approx((3.2 - 3.0) * R / B)
    for _ in range(99):
        robot.step(np.full(100, 3.0), np.full(100, 3.2))
    x, y, theta = robot.pose
    assert theta > 0 and y > 0 and x > 0


def test_straight_line_on_ideal_wheels() -> None:
    robot = body(RobotParams.ideal())
    for _ in range(100):
        blk = robot.step(np.full(100, 4.0), np.full(100, 4.0))
    assert robot.pose[1:] == (0.0, 0.0)
    assert robot.pose[0] == pytest.approx(4.0 * R * 1.0, rel=1e-12)
    assert np.all(blk.yaw_rate_rad_s == 0.0)


def test_unequal_diameters_curve_about_ed_minus_one_over_b() -> None:
    ed = 1.005
    p = RobotParams.ideal(wheel_diameter_ratio=ed)
    robot = body(p)
    omega = np.full(100, 0.5 / R)  # equal wheel angular speeds, as equal encoder rates
    for _ in range(2000):  # 20 s at 0.5 m/s: 10 m of path
        robot.step(omega, omega)
    x, y, theta = robot.pose
    kappa = 2 * (ed - 1) / (B * (ed + 1))  # ~ (E_d - 1) / b per metre
    assert kappa == pytest.approx((ed - 1) / B, rel=3e-3)
    assert theta == pytest.approx(10.0 * kappa, rel=1e-9)
    assert y == pytest.approx((1 - math.cos(10.0 * kappa)) / kappa, rel=1e-9)
    assert x == pytest.approx(math.sin(10.0 * kappa) / kappa, rel=1e-9)
    assert 0.55 < y < 0.7  # BRIEF: b = 0.4 m, E_d = 1.005 -> about 0.6 m after 10 m
    assert p.effective_diameter_ratio == pytest.approx(ed)


def test_default_error_model_geometry() -> None:
    p = RobotParams()
    r_left, r_right = p.wheel_radii_m
    assert (r_left + r_right) == pytest.approx(0.150, rel=1e-3)
    assert p.effective_diameter_ratio == pytest.approx(1.003 / (1 - 2e-4))
    assert p.true_wheelbase_m == pytest.approx(0.404)


def test_robot_at_rest_stays_exactly_at_rest() -> None:
    robot = body(RobotParams(), seed=5)  # disturbance and slip on
    zero = np.zeros(100)
    for _ in range(500):
        blk = robot.step(zero, zero, 1.0)
    assert robot.pose == (0.0, 0.0, 0.0)
    assert np.all(blk.yaw_rate_rad_s == 0.0)
    assert robot.floor_factors != (1.0, 1.0)  # the floor is sampled, it just does not act


def test_block_split_invariance_with_disturbance() -> None:
    n = 3000
    v = np.minimum(np.arange(n) * 1e-4, 0.4)
    w = 0.2 * np.sin(np.arange(n) / 500.0)
    left, right = omegas(v, w)
    whole = run(body(RobotParams(), 3), left, right, [100] * 30)
    r2 = body(RobotParams(), 3)
    parts = run(r2, left, right, [50, 50, 37, 263, 1, 99, *([100] * 25)])
    assert r2.pose == pytest.approx(whole[-1][:3], abs=1e-12)
    yaw_whole = np.concatenate([b.yaw_rate_rad_s for b in whole])
    yaw_parts = np.concatenate([b.yaw_rate_rad_s for b in parts])
    np.testing.assert_allclose(yaw_parts, yaw_whole, rtol=0, atol=1e-15)


def test_same_seed_same_path_different_seed_differs() -> None:
    left, right = omegas(np.full(5000, 0.4), np.zeros(5000))
    a = run(body(RobotParams(), 8), left, right, [100] * 50)[-1]
    b = run(body(RobotParams(), 8), left, right, [100] * 50)[-1]
    c = run(body(RobotParams(), 9), left, right, [100] * 50)[-1]
    assert a[:3] == b[:3]
    assert a[:3] != c[:3]


def test_hard_start_slips_and_kicks_the_heading() -> None:
    p = RobotParams.ideal(slip_enabled=True, right_grip_ratio=0.95)
    robot = body(p)
    omega = np.full(100, 1.0 / R)  # a 0 -> 1 m/s step in one tick: far above mu g
    blocks = [robot.step(omega, omega) for _ in range(30)]
    g = np.concatenate([b.ground_m_s for b in blocks], axis=1)
    lim_left, lim_right = p.traction_limits_m_s2
    assert np.diff(g[0])[:100].max() == pytest.approx(lim_left * DT, rel=1e-9)
    assert g[0, 0] == pytest.approx(lim_left * DT) and g[1, 0] == pytest.approx(lim_right * DT)
    assert g[0, -1] == 1.0 and g[1, -1] == 1.0  # grip regained
    assert robot.pose[2] < 0  # the right wheel slipped longer: a kick to the right
    # the same start without slip stays straight
    straight = body(RobotParams.ideal())
    for _ in range(30):
        straight.step(omega, omega)
    assert straight.pose[2] == 0.0


def test_gentle_start_does_not_slip() -> None:
    robot = body(RobotParams.ideal(slip_enabled=True))
    ramp = np.minimum(np.arange(1, 3001) * 1e-4, 0.3) / R  # 1 m/s^2
    blocks = run(robot, ramp, ramp, [100] * 30)
    g = np.concatenate([b.ground_m_s for b in blocks], axis=1)
    np.testing.assert_allclose(g[0], ramp * R, rtol=0, atol=1e-15)


def test_rate_limiter_matches_recursion_in_both_directions() -> None:
    rng = np.random.default_rng(2)
    cases = [
        np.concatenate([np.full(50, 1.0), np.full(50, 0.0)]),  # up, then down: both limits
        np.cumsum(rng.normal(0, 0.02, 300)),
        np.full(80, -2.0),
    ]
    for target in cases:
        ref, y = np.empty_like(target), 0.1
        for k, t in enumerate(target):
            y += min(max(t - y, -0.03), 0.03)
            ref[k] = y
        np.testing.assert_allclose(_rate_limit(target, 0.1, 0.03), ref, rtol=0, atol=1e-12)


def test_floor_map_has_the_configured_spread_and_correlation_length() -> None:
    p = RobotParams()
    floor = body(p, seed=11).floor
    rng = np.random.default_rng(0)
    pts = rng.uniform(-50.0, 50.0, (2, 4000))
    f = floor.at(pts)
    # 64 random Fourier modes: the spread over the floor is sigma to within the modes' own
    # sampling error (a few / sqrt(64) of it), and the field is centred
    assert np.std(f) == pytest.approx(p.floor_sigma, rel=0.25)
    assert abs(np.mean(f)) < 0.2 * p.floor_sigma
    # correlation at one length: exp(-1/2) = 0.61 for the squared-exponential covariance
    shifted = floor.at(pts + np.array([[p.floor_length_m], [0.0]]))
    corr = np.corrcoef(f, shifted)[0, 1]
    assert 0.4 < corr < 0.8
    far = floor.at(pts + np.array([[10 * p.floor_length_m], [0.0]]))
    assert abs(np.corrcoef(f, far)[0, 1]) < 0.15


def test_floor_is_fixed_in_space_so_its_deviation_does_not_grow_with_speed() -> None:
    """The same straight path at two speeds meets the same floor: the same lateral offset
    after the same distance (a time-correlated disturbance would not give that)."""
    ends = []
    for v in (0.16, 0.48):
        n = round(2.0 / v / DT / 100) * 100  # 2 m
        left, right = omegas(np.full(n, v), np.zeros(n))
        robot = body(RobotParams.ideal(floor_sigma=0.0025), seed=4)
        run(robot, left, right, [100] * (n // 100))
        ends.append(robot.pose)
    assert ends[0][1] != 0.0
    # held over 10 ms, the floor is sampled every 1.6 mm at 0.16 m/s and every 4.8 mm at
    # 0.48 m/s, 1-2 % of its 0.2 m correlation length: the offsets agree to a few per cent
    assert ends[1][1] == pytest.approx(ends[0][1], rel=0.05)
    assert ends[1][2] == pytest.approx(ends[0][2], rel=0.05)


def test_floor_disturbs_a_turn_on_the_spot() -> None:
    n = 20000  # 2 s at 0.32 m/s per wheel: about 1.5 turns
    w = np.full(n, 0.32 / 0.2)
    left, right = omegas(np.zeros(n), w)
    ideal = body(RobotParams.ideal(), seed=2)
    rough = body(RobotParams.ideal(floor_sigma=0.0025), seed=2)
    run(ideal, left, right, [100] * 200)
    run(rough, left, right, [100] * 200)
    err = rough.pose[2] - ideal.pose[2]
    assert err != 0.0
    # |error| is of order sigma * turned angle (each wheel's factor averaged over a few
    # correlation lengths); far below 1 % of the angle
    assert abs(err) < 0.01 * ideal.pose[2]
