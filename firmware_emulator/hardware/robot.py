"""Differential-drive body of Voyager II and its TRUE pose (ground truth, never shown to firmware).

Convention (REP-103): x forward, y left, yaw theta counter-clockwise positive, so with ground
speeds u_L, u_R of the left and right wheels ``v = (u_L + u_R) / 2`` and ``w = (u_R - u_L) / b``:
the right wheel faster turns LEFT (positive w). The paper's eq. (2)/(4) use the opposite sign
(``w = (u1 - u2) / S``, "left faster turns right" with u1 the left wheel); its w is our -w.

Per tick k (speeds constant over the 100 us tick), the pose advances along the exact arc::

    theta_{k+1} = theta_k + w_k dt
    x_{k+1} = x_k + v_k dt sinc(w_k dt / 2) cos(theta_k + w_k dt / 2)
    y_{k+1} = y_k + v_k dt sinc(w_k dt / 2) sin(theta_k + w_k dt / 2)

with ``sinc(h) = sin(h) / h``. This is algebraically the exact arc update of ros2_control's
diff_drive_controller, ``x += v/w (sin(theta + w dt) - sin theta)``, written so that at tiny
``w dt`` it tends smoothly to that controller's second-order (midpoint) fallback instead of
switching branches. Per block, the mid-tick headings relative to the block start come from one
triangular matrix product, the displacement in the block-start frame from one (2, n) @ (n,)
product, and a single rotation by the start heading adds it to the pose: no loop over ticks.
Only the pose after the block is kept (the per-tick yaw rate, speed and ground speeds are
returned); the 10 kHz path itself is not stored.

Error sources (Borenstein & Feng's systematic / non-systematic split, paper section II):

- unequal wheel diameters ``E_d = D_R / D_L`` with the mean diameter kept (UMBmark
  convention), a mean-diameter scale error, wheelbase error ``E_b = b_true / b_nominal``;
- load asymmetry: extra compression of one tyre's rolling radius under load;
- floor irregularities: a seeded map fixed in space (:class:`FloorMap`), a small relative
  change of each wheel's ground speed where its contact patch rolls (undulation, grain, joints),
  so the yaw it causes depends on where the wheels are, not on how fast they get there; in a
  turn on the spot both wheels roll over their own patch of floor (scrub), so turns err too;
- slip at a hard start: each wheel's ground speed can change by at most its traction limit
  (``mu * g``, the right wheel a little less) per second; the wheel surface keeps the speed the
  controller imposes (so the encoder over-counts) and unequal slip gives a yaw kick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .blockfilter import MAX_CHUNK
from .timebase import TICK_S, TICKS_PER_SERVO

STANDARD_GRAVITY_M_S2: float = 9.80665


@dataclass(frozen=True)
class RobotParams:
    """Geometry and error model of the body. Units in the field names.

    Sources of the defaults:

    - ``wheel_diameter_m`` 0.150 m: nominal drive-wheel diameter (assumption; the paper gives no
      figure). ``wheelbase_m`` 0.40 m: nominal wheel separation (BRIEF section 2).
    - ``wheel_diameter_ratio`` E_d = D_R / D_L = 1.003: "a few tenths of a percent are
      typical" (Borenstein & Feng, UMBmark, 1996). The heading curvature is about (E_d - 1) / b
      per metre.
    - ``wheelbase_ratio`` E_b = b_effective / b_nominal = 1.01: ASSUMPTION, range 1.00-1.03.
      No source gives Voyager II's effective wheelbase. Borenstein & Feng ("Measurement and
      correction of systematic odometry errors in mobile robots", IEEE T-RA 12(6), 1996) name
      the uncertainty about the effective wheelbase one of the two dominant systematic errors
      of differential drives (tyres touch the floor over a contact patch, not at a point); the
      range is geometry: a 20-40 mm wide patch on a 0.40 m track spans +-2.5-5 % of it, and
      scrub of the patches and castors in turns on the spot makes the body turn less than the
      encoders say (E_b >= 1). 1.01 is the middle of the lower half of that range, not a
      measured value (it was raised from 1.002 in issue 7 because 1.002 made encoder turns
      beat the gyro's; the report shows the turn verdicts across the whole range).
    - ``mean_diameter_ratio`` 1.0: true mean diameter / nominal (distance scale error).
    - ``load_compression_left`` 2e-4, ``load_compression_right`` 0: relative loss of rolling
      radius under the static load; the paper: "the loads upon two wheels are not the same, so
      the distortion is different". Assumed small; adds to the effective E_d.
    - ``floor_sigma`` 0.0025, ``floor_length_m`` 0.20 m, ``floor_modes`` 64,
      ``floor_update_ticks`` 100: the floor map (:class:`FloorMap`). ASSUMPTION (no source gives
      a figure for the paper's floor; range 0-0.01 for ``floor_sigma``, 0.05-1 m for the
      length): each wheel's ground speed is scaled by ``1 + f(x, y)`` where ``f`` is a
      stationary Gaussian field of std ``floor_sigma`` and Gaussian correlation length
      ``floor_length_m`` over the floor, drawn once per seed as a sum of ``floor_modes`` random
      Fourier modes. On a straight run the two wheels 0.4 m apart see nearly independent
      values, so the path curvature ``(f_R - f_L) / b`` has std ``sqrt(2) * 0.0025 / 0.404`` =
      0.0088 1/m, the magnitude the earlier time-correlated model used (0.2 deg/s at 0.4 m/s),
      now fixed in space. Sampled where the wheels are at every ``floor_update_ticks`` (10 ms:
      4.8 mm of travel at 0.48 m/s, 2 % of the correlation length) and held in between.
    - ``slip_enabled`` True, ``friction_coefficient`` 0.6 (rubber on ceramic tile, assumed),
      ``right_grip_ratio`` 0.95 (right wheel's traction relative to the left, assumed): the
      paper's "noticeable slippage" at a fast start. It only acts when the imposed wheel
      acceleration exceeds mu*g (5.9 m/s^2), far above the default motor limit of 1 m/s^2.
    """

    wheel_diameter_m: float = 0.150
    wheelbase_m: float = 0.40
    wheel_diameter_ratio: float = 1.003
    mean_diameter_ratio: float = 1.0
    wheelbase_ratio: float = 1.01
    load_compression_left: float = 2e-4
    load_compression_right: float = 0.0
    floor_sigma: float = 0.0025
    floor_length_m: float = 0.20
    floor_modes: int = 64
    floor_update_ticks: int = TICKS_PER_SERVO
    slip_enabled: bool = True
    friction_coefficient: float = 0.6
    right_grip_ratio: float = 0.95
    tick_s: float = TICK_S

    def __post_init__(self) -> None:
        if self.wheel_diameter_m <= 0.0 or self.wheelbase_m <= 0.0:
            raise ValueError("wheel diameter and wheelbase must be positive")
        if min(self.wheel_diameter_ratio, self.mean_diameter_ratio, self.wheelbase_ratio) <= 0:
            raise ValueError("ratios must be positive")
        if self.floor_sigma < 0.0 or self.floor_length_m <= 0.0 or self.floor_modes < 1:
            raise ValueError("floor sigma must be >= 0, its length and modes positive")
        if self.floor_update_ticks < 1:
            raise ValueError("floor update interval must be at least one tick")
        if self.friction_coefficient <= 0.0 or self.right_grip_ratio <= 0.0:
            raise ValueError("traction parameters must be positive")

    @classmethod
    def ideal(cls, **overrides: Any) -> RobotParams:
        """Perfect wheels, wheelbase and floor, no slip; keyword arguments override fields."""
        base = cls(
            wheel_diameter_ratio=1.0,
            wheelbase_ratio=1.0,
            load_compression_left=0.0,
            load_compression_right=0.0,
            floor_sigma=0.0,
            slip_enabled=False,
        )
        return replace(base, **overrides)

    @property
    def wheel_radii_m(self) -> tuple[float, float]:
        """Effective rolling radii (left, right): E_d split about the mean, then compressed."""
        mean = self.wheel_diameter_m * self.mean_diameter_ratio
        d_left = 2.0 * mean / (1.0 + self.wheel_diameter_ratio)
        d_right = self.wheel_diameter_ratio * d_left
        return (
            0.5 * d_left * (1.0 - self.load_compression_left),
            0.5 * d_right * (1.0 - self.load_compression_right),
        )

    @property
    def effective_diameter_ratio(self) -> float:
        """Effective D_R / D_L including the load compression."""
        r_left, r_right = self.wheel_radii_m
        return r_right / r_left

    @property
    def true_wheelbase_m(self) -> float:
        """b_true = E_b * b_nominal."""
        return self.wheelbase_m * self.wheelbase_ratio

    @property
    def traction_limits_m_s2(self) -> tuple[float, float]:
        """Largest ground-speed change per second each wheel can transmit (left, right)."""
        a = self.friction_coefficient * STANDARD_GRAVITY_M_S2
        return a, a * self.right_grip_ratio


class RobotBlock(NamedTuple):
    """Ground truth over one block: the pose after its last tick, rates per tick (n,).

    (A NamedTuple rather than a frozen dataclass: it is built every block and is 3x cheaper.)
    """

    x_m: float
    y_m: float
    theta_rad: float
    """Unwrapped heading after the block, counter-clockwise positive."""
    yaw_rate_rad_s: NDArray[np.float64]
    """True body yaw rate during each tick (what the gyro senses), shape (n,)."""
    speed_m_s: NDArray[np.float64]
    """Forward speed v of the axle midpoint during each tick, shape (n,)."""
    ground_m_s: NDArray[np.float64]
    """Ground speeds of the (left, right) wheel contacts during each tick, shape (2, n)."""


def _rate_limit(target: NDArray[np.float64], y0: float, step: float) -> NDArray[np.float64]:
    """``y[k] = y[k-1] + clip(target[k] - y[k-1], -step, step)`` over a block.

    If only the upward (or only the downward) limit ever acts, the recursion unrolls to a
    running minimum (maximum): ``y[k] = min(target[k], y[k-1] + step)`` gives
    ``y[k] = (k+1) step + min(y0, min_{j<=k} (target[j] - (j+1) step))`` (and the mirror image).
    That candidate is exact whenever it never falls faster (rises faster) than ``step``; a block
    where slip acts in both directions (never seen in practice) falls back to a Python loop.
    """
    n = target.shape[0]
    ramp = step * np.arange(1, n + 1, dtype=np.float64)
    up = np.minimum.accumulate(np.minimum(target - ramp, y0)) + ramp
    if np.all(np.diff(up, prepend=y0) >= -step * (1.0 + 1e-12)):
        return up
    down = np.maximum.accumulate(np.maximum(target + ramp, y0)) - ramp
    if np.all(np.diff(down, prepend=y0) <= step * (1.0 + 1e-12)):
        return down
    out = np.empty(n)  # pragma: no cover - pathological input only
    y = y0
    for k in range(n):
        y += min(max(float(target[k]) - y, -step), step)
        out[k] = y
    return out


class Robot:
    """The body: wheel angular speeds in, true pose and yaw rate out.

    ``rng`` draws the floor map once, at construction (the floor is fixed for the robot's
    life; :meth:`reseed` leaves it). ``start_tick`` is the absolute tick of the first step (it
    places the 10 ms knots at which the floor is sampled under the wheels).
    """

    __slots__ = (
        "_floor",
        "_floor_f",
        "_floor_origin",
        "_grip_bound",
        "_ground",
        "_inv_b",
        "_mid_mats",
        "_radii",
        "_rng",
        "_surface",
        "_theta",
        "_tick",
        "_x",
        "_y",
        "extra_yaw_rad_s",
        "params",
    )

    def __init__(
        self, params: RobotParams | None = None, *, rng: np.random.Generator, start_tick: int = 0
    ) -> None:
        p = params if params is not None else RobotParams()
        self.params = p
        r_left, r_right = p.wheel_radii_m
        self._radii = np.array([[r_left], [r_right]])
        self._inv_b = 1.0 / p.true_wheelbase_m
        self._mid_mats: dict[int, NDArray[np.float64]] = {}
        self._floor = FloorMap(p.floor_sigma, p.floor_length_m, p.floor_modes, rng)
        self._floor_f: NDArray[np.float64] | None = None  # (fL, fR) held since the last knot
        self._floor_origin = int(start_tick)  # knots at origin + k * floor_update_ticks
        self.extra_yaw_rad_s = 0.0
        """A yaw rate added to the body's (rad/s), for identifying the heading loop; 0."""
        # imposed accelerations below this can never break traction (see _apply_traction)
        r_max = max(r_left, r_right) * 2.0 / p.wheel_diameter_m
        self._grip_bound = min(p.traction_limits_m_s2) / r_max
        self._ground = [0.0, 0.0]  # ground speeds of the wheel contacts (m/s)
        self._surface = [0.0, 0.0]  # wheel surface speeds at the end of the last block (m/s)
        self._x = 0.0
        self._y = 0.0
        self._theta = 0.0
        self._tick = int(start_tick)
        self._rng = rng
        self.reseed(rng)

    def reseed(self, rng: np.random.Generator) -> None:
        """An epoch boundary: the body has no process noise left (the floor is a map, fixed in
        space); the floor's sampling grid restarts here (so what follows does not depend on
        the tick the epoch fell on) and ``rng`` is kept for models that may draw from it."""
        self._rng = rng
        self._floor_origin = self._tick
        self._floor_f = None

    def reset_pose(self, x_m: float = 0.0, y_m: float = 0.0, theta_rad: float = 0.0) -> None:
        """Put the robot at a pose (the start line of a run). Speeds are untouched."""
        self._x, self._y, self._theta = float(x_m), float(y_m), float(theta_rad)

    def step(
        self,
        omega_left: NDArray[np.float64],
        omega_right: NDArray[np.float64],
        max_surface_accel_m_s2: float | None = None,
    ) -> RobotBlock:
        """Advance one block from the wheel angular speeds (rad/s, forward positive, (n,)).

        ``max_surface_accel_m_s2``: an optional bound on the imposed surface acceleration at the
        nominal diameter (the motor's limit). When it is below the traction limits and no wheel
        is slipping, the slip model provably cannot act and is skipped.
        """
        return self.step_stacked(np.stack((omega_left, omega_right)), max_surface_accel_m_s2)

    def step_stacked(
        self, omega: NDArray[np.float64], max_surface_accel_m_s2: float | None = None
    ) -> RobotBlock:
        """:meth:`step` with the wheel speeds as one (2, n) array (left row, right row)."""
        p = self.params
        n = omega.shape[1]
        ground = omega * self._radii  # surface speeds at the true rolling radii
        if p.slip_enabled:
            surface_end = [float(ground[0, -1]), float(ground[1, -1])]
            self._apply_traction(ground, max_surface_accel_m_s2)
            self._surface = surface_end
        self._ground = [float(ground[0, -1]), float(ground[1, -1])]
        if self._floor.sigma == 0.0:
            return self._kinematics(ground)
        # the floor is sampled under the wheels at the knots (absolute multiples of
        # floor_update_ticks): cut the block there so the pose at each knot is known
        h = p.floor_update_ticks
        into = (self._tick - self._floor_origin) % h
        cuts = list(range(h - into, n, h))
        if not cuts:
            return self._kinematics(self._on_floor(ground))
        parts = [self._kinematics(self._on_floor(g)) for g in np.split(ground, cuts, axis=1)]
        return RobotBlock(self._x, self._y, self._theta,
                          np.concatenate([b.yaw_rate_rad_s for b in parts]),
                          np.concatenate([b.speed_m_s for b in parts]),
                          np.concatenate([b.ground_m_s for b in parts], axis=1))

    def _on_floor(self, ground: NDArray[np.float64]) -> NDArray[np.float64]:
        """Ground speeds (2, n) of a chunk inside one floor interval, scaled by 1 + f."""
        h = self.params.floor_update_ticks
        if self._floor_f is None or (self._tick - self._floor_origin) % h == 0:
            half = 0.5 * self.params.true_wheelbase_m
            c, s_ = math.cos(self._theta), math.sin(self._theta)
            pts = np.array([[self._x - half * s_, self._x + half * s_],
                            [self._y + half * c, self._y - half * c]])
            self._floor_f = 1.0 + self._floor.at(pts)
        return ground * self._floor_f[:, None]

    def _kinematics(self, ground: NDArray[np.float64]) -> RobotBlock:
        """Advance the pose along the exact arcs of one chunk of ground speeds (2, n)."""
        dt = self.params.tick_s
        n = ground.shape[1]
        self._tick += n
        # v = (uL + uR) / 2 and w = (uR - uL) / b. Elementwise, not a 2x2 matrix product:
        # BLAS fuses multiply-adds, which would leave a 1e-17 rad/s yaw rate on perfectly
        # equal wheels instead of exactly zero.
        v = ground[0] + ground[1]
        v *= 0.5
        w = ground[1] - ground[0]
        w *= self._inv_b
        if self.extra_yaw_rad_s:  # an experimenter's yaw-rate disturbance (loop identification)
            w += self.extra_yaw_rad_s

        # Mid-tick headings relative to the block start, phi_k = dt (sum_{j<k} w_j + w_k / 2):
        # one triangular matrix-vector product instead of cumsum, scale and subtract.
        if n <= MAX_CHUNK:
            phi = self._mid_heading_matrix(n) @ w
        else:  # long blocks: the same sums without an n x n matrix
            phi = np.cumsum(w)
            phi -= 0.5 * w
            phi *= dt
        # Chord factor sinc(h) = sin(h)/h of the exact arc, h = w dt / 2. For |h| < 1e-4
        # (|w| < 2 rad/s at 100 us) 1 - h^2/6 is exact in float64 (next term h^4/120 < 1e-18);
        # the series to h^4 up to |h| < 2e-3; beyond that sin(h)/h itself.
        w2 = w * w
        h2max = float(w2.max()) * (0.25 * dt * dt)
        if h2max < 1e-8:
            sinc = w2
            sinc *= -dt * dt / 24.0  # -h^2 / 6
            sinc += 1.0
        elif h2max < 4e-6:
            h2 = w2 * (0.25 * dt * dt)
            sinc = h2 * (1.0 / 120.0)
            sinc -= 1.0 / 6.0
            sinc *= h2
            sinc += 1.0
        else:
            half = w * (0.5 * dt)
            sinc = np.sin(half)
            np.divide(sinc, half, out=sinc, where=half != 0.0)
            sinc[half == 0.0] = 1.0
        sinc *= v  # chord length / dt of each tick
        # displacement in the block-start frame, then one rotation by the start heading
        trig = np.empty((2, n))
        np.cos(phi, out=trig[0])
        np.sin(phi, out=trig[1])
        fwd, left = (trig @ sinc).tolist()
        fwd *= dt
        left *= dt
        c0 = math.cos(self._theta)
        s0 = math.sin(self._theta)
        self._x += c0 * fwd - s0 * left
        self._y += s0 * fwd + c0 * left
        self._theta += float(phi[-1]) + 0.5 * dt * float(w[-1])
        return RobotBlock(self._x, self._y, self._theta, w, v, ground)

    def _mid_heading_matrix(self, n: int) -> NDArray[np.float64]:
        m = self._mid_mats.get(n)
        if m is None:
            dt = self.params.tick_s
            m = np.tril(np.full((n, n), dt), -1) + np.eye(n) * (0.5 * dt)
            self._mid_mats[n] = m
        return m

    def _apply_traction(
        self, ground: NDArray[np.float64], max_surface_accel_m_s2: float | None
    ) -> None:
        """Turn the surface speeds in ``ground`` (2, n) into ground speeds, in place."""
        if (
            max_surface_accel_m_s2 is not None
            and max_surface_accel_m_s2 < self._grip_bound
            and self._ground == self._surface
        ):
            # Both wheels gripped at the end of the last block and the imposed acceleration
            # stays below traction: the ground speed equals the surface speed throughout.
            return
        p = self.params
        limits = p.traction_limits_m_s2
        for ch in (0, 1):
            row = ground[ch]
            step = limits[ch] * p.tick_s
            g0 = self._ground[ch]
            if abs(float(row[0]) - g0) <= step and np.all(np.abs(np.diff(row)) <= step):
                continue  # gripping throughout: ground speed = surface speed
            ground[ch] = _rate_limit(row, g0, step)

    # ---- ground truth ---------------------------------------------------------------------

    @property
    def pose(self) -> tuple[float, float, float]:
        """True (x_m, y_m, theta_rad) after the last tick; theta unwrapped."""
        return self._x, self._y, self._theta

    @property
    def ground_speeds_m_s(self) -> tuple[float, float]:
        """True ground speeds of the left and right wheel contacts after the last tick."""
        return self._ground[0], self._ground[1]

    @property
    def floor_factors(self) -> tuple[float, float]:
        """(1 + f) under the (left, right) wheel at the last floor sample (1, 1 before)."""
        f = self._floor_f
        return (1.0, 1.0) if f is None else (float(f[0]), float(f[1]))

    @property
    def floor(self) -> FloorMap:
        """The floor map (ground truth)."""
        return self._floor


class FloorMap:
    """A seeded floor: the relative ground-speed change ``f(x, y)`` of a wheel rolling there.

    A stationary Gaussian field of std ``sigma`` with the squared-exponential covariance
    ``sigma^2 exp(-d^2 / (2 length^2))``, built from ``modes`` random Fourier modes (wave
    vectors drawn from the covariance's spectrum, N(0, I / length^2), and uniform phases):
    ``f(p) = sigma sqrt(2 / modes) sum_m cos(k_m . p + phase_m)``. Drawn once from ``rng``
    (two normals and one uniform per mode), nothing drawn when ``sigma`` is 0.
    """

    __slots__ = ("_amp", "_k", "_phase", "sigma")

    def __init__(self, sigma: float, length_m: float, modes: int,
                 rng: np.random.Generator) -> None:
        self.sigma = float(sigma)
        if self.sigma == 0.0:
            self._k = np.zeros((0, 2))
            self._phase = np.zeros(0)
            self._amp = 0.0
            return
        self._k = rng.standard_normal((modes, 2)) / length_m
        self._phase = rng.uniform(0.0, 2.0 * math.pi, modes)
        self._amp = self.sigma * math.sqrt(2.0 / modes)

    def at(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """``f`` at points given as a (2, m) array of (x, y) in metres; shape (m,)."""
        if self.sigma == 0.0:
            return np.zeros(points.shape[1])
        arg = self._k @ points
        arg += self._phase[:, None]
        return self._amp * np.cos(arg).sum(axis=0)
