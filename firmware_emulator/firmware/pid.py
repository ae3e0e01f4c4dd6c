"""Incremental digital PID with a dead zone: the paper's eq. 9-16 in this project's signs.

Units: error e in mdeg (int32), output du in um/s (int32), gains A, B, C in Q16 um/s per mdeg.
With the parameters kp [1e-3 mm/s/deg = um/s/deg], ti [ms], td [ms] and T = 10 ms (eq. 10)::

    A = Kp (1 + T/Ti + Td/T),   B = Kp (1 + 2 Td/T),   C = Kp Td/T     (T/Ti = 0 when Ti = 0)

and each servo period (eq. 11, 14-16)::

    if |e(k)| > eps:  du(k) = du(k-1) + A e(k) - B e(k-1) + C e(k-2)     clamped to +-max_du
    else:             du(k) = du(k-1)                                   (dead zone: hold)
    e(k-2) <- e(k-1);  e(k-1) <- e(k)                                   (always)

with e(-1) = e(-2) = 0 at the start of each move (eq. 12).

Widths (identical in the C firmware, firmware/core/pid.c): the gains are saturated to int32 and
e is clamped to +-2**30 mdeg, so each product is below 2**61 and A e - B e1 + C e2 fits int64.
"""

from __future__ import annotations

from .fixedpoint import Q16, clamp, div_round, rshift_round, sat32

SERVO_PERIOD_MS = 10
E_LIMIT = 1 << 30
"""|e| is clamped to this (3000 turns) before the products (int64 in C)."""


def pid_gains_q16(kp_raw: int, ti_ms: int, td_ms: int,
                  period_ms: int = SERVO_PERIOD_MS) -> tuple[int, int, int]:
    """(A, B, C) of eq. 10 in Q16 um/s per mdeg from the raw parameters kp, ti, td.

    kp_raw is um/s per degree, i.e. kp_raw/1000 um/s per mdeg: ``Kp_q16 = kp_raw * 2**16/1000``.
    Each term is rounded once from the raw values (int64: kp_raw * 2**16 * td < 2**53).
    """
    num = kp_raw << Q16
    p = div_round(num, 1000)
    i = div_round(num * period_ms, 1000 * ti_ms) if ti_ms > 0 else 0
    d = div_round(num * td_ms, 1000 * period_ms)
    return p + i + d, p + 2 * d, d


def gain_q16_to_raw(gain_q16: int) -> int:
    """A gain in Q16 um/s per mdeg as the PARAM_VALUE raw value (1e-3 mm/s/deg), int32."""
    return sat32(div_round(gain_q16 * 1000, 1 << Q16))


class IncrementalPid:
    """The heading controller's state and step."""

    __slots__ = ("a", "b", "c", "dead_zone_mdeg", "du_um_s", "e1", "e2", "in_dead_zone",
                 "max_du_um_s")

    def __init__(self) -> None:
        self.a = self.b = self.c = 0
        self.dead_zone_mdeg = 0
        self.max_du_um_s = 0
        self.du_um_s = 0
        self.e1 = 0
        self.e2 = 0
        self.in_dead_zone = False

    def configure(self, kp_raw: int, ti_ms: int, td_ms: int, dead_zone_mdeg: int,
                  max_du_mm_s: int) -> None:
        """Derive A, B, C (eq. 10) and the limits; the controller's state is kept (live tuning)."""
        a, b, c = pid_gains_q16(kp_raw, ti_ms, td_ms)
        self.a, self.b, self.c = sat32(a), sat32(b), sat32(c)  # int32 gains (see above)
        self.dead_zone_mdeg = dead_zone_mdeg
        self.max_du_um_s = max_du_mm_s * 1000
        self.du_um_s = clamp(self.du_um_s, -self.max_du_um_s, self.max_du_um_s)

    def reset(self) -> None:
        """Start of a move (eq. 12): e(k-1) = e(k-2) = 0 and no differential speed."""
        self.e1 = 0
        self.e2 = 0
        self.du_um_s = 0
        self.in_dead_zone = False

    def step(self, e_mdeg: int) -> int:
        """One servo period: error in mdeg -> differential speed du in um/s."""
        e = clamp(e_mdeg, -E_LIMIT, E_LIMIT)
        if -self.dead_zone_mdeg <= e <= self.dead_zone_mdeg:
            self.in_dead_zone = True  # eq. 14 not applied: du(k) = du(k-1)
        else:
            self.in_dead_zone = False
            inc = rshift_round(self.a * e - self.b * self.e1 + self.c * self.e2, Q16)  # eq. 11
            lim = self.max_du_um_s
            du = self.du_um_s + inc
            self.du_um_s = lim if du > lim else -lim if du < -lim else du
        self.e2 = self.e1  # eq. 15
        self.e1 = e  # eq. 16
        return self.du_um_s

