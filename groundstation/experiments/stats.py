"""Mean, spread and confidence intervals of repeated runs, and two-sided verdicts.

The paper averaged repeated runs at each setting. A reproduction's result is a mean over seeds
with a sampling error; it *reproduces* a figure of the paper only when that figure lies inside
the mean's 95 % confidence interval (Student's t), and is otherwise better or worse than the
paper (BRIEF section 7: verdicts must be able to fail).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
         2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
         2.060, 2.056, 2.052, 2.048, 2.045, 2.042)


def t975(df: int) -> float:
    """Two-sided 95 % quantile of Student's t with ``df`` degrees of freedom (table to 30,
    then 1.96 + 2.4 / df, within 0.002 of the exact value)."""
    if df < 1:
        raise ValueError("a confidence interval needs at least two values")
    return _T975[df - 1] if df <= len(_T975) else 1.96 + 2.4 / df


@dataclass(frozen=True)
class Spread:
    """Mean, sample standard deviation (0 for a single run) and count of some values."""

    mean: float
    std: float
    n: int

    @classmethod
    def of(cls, values: Iterable[float]) -> Spread:
        vals = [float(v) for v in values if v is not None and not math.isnan(float(v))]
        n = len(vals)
        if n == 0:
            return cls(float("nan"), float("nan"), 0)
        mean = sum(vals) / n
        var = sum((v - mean) ** 2 for v in vals) / (n - 1) if n > 1 else 0.0
        return cls(mean, math.sqrt(var), n)

    @property
    def half_width(self) -> float:
        """Half-width of the 95 % confidence interval of the mean (nan below two values)."""
        if self.n < 2:
            return float("nan")
        return t975(self.n - 1) * self.std / math.sqrt(self.n)

    @property
    def ci95(self) -> tuple[float, float]:
        """95 % confidence interval of the mean (nan, nan below two values)."""
        h = self.half_width
        return (self.mean - h, self.mean + h)

    def fmt_ci(self, digits: int = 1, unit: str = "") -> str:
        """``12.3 mm (95 % CI 9.1-15.5, n = 20)``; without a CI for a single value."""
        if self.n < 2:
            return self.fmt(digits, unit) + (" (1 run: no CI)" if self.n else "")
        tail = f" {unit}" if unit else ""
        lo, hi = self.ci95
        return (f"{self.mean:.{digits}f}{tail} (95 % CI {lo:.{digits}f} to {hi:.{digits}f}, "
                f"n = {self.n})")

    def fmt(self, digits: int = 1, unit: str = "") -> str:
        """``12.3 ± 4.5 unit`` (``—`` without values)."""
        if self.n == 0:
            return "—"
        tail = f" {unit}" if unit else ""
        if self.n == 1:
            return f"{self.mean:.{digits}f}{tail}"
        return f"{self.mean:.{digits}f} ± {self.std:.{digits}f}{tail}"


def paired_difference(minuend: Mapping[int, float], subtrahend: Mapping[int, float]) -> Spread:
    """Per seed ``minuend - subtrahend`` over the seeds both have (common random numbers: the
    paired comparison of two settings), in the seeds' order in ``minuend``."""
    return Spread.of(minuend[k] - subtrahend[k] for k in minuend if k in subtrahend)


def versus_paper(result: Spread, paper: float) -> str | None:
    """Two-sided verdict of an error (smaller is better) against the paper's figure:
    "reproduced" when the figure is inside the 95 % CI, "better" when the whole CI is below
    it, "worse" when above; None when there is no CI (fewer than two runs)."""
    if result.n < 2:
        return None
    lo, hi = result.ci95
    if lo <= paper <= hi:
        return "reproduced"
    return "better" if hi < paper else "worse"


def positive(result: Spread) -> bool | None:
    """Whether a (paired) difference is positive with 95 % confidence: its CI lies above 0.
    False when the CI reaches 0 or below; None without a CI."""
    if result.n < 2:
        return None
    return result.ci95[0] > 0.0


def welch(a: Spread, b: Spread) -> tuple[float, float]:
    """95 % CI of mean(a) - mean(b) for independent samples (Welch-Satterthwaite)."""
    if a.n < 2 or b.n < 2:
        return (float("nan"), float("nan"))
    va, vb = a.std**2 / a.n, b.std**2 / b.n
    se = math.sqrt(va + vb)
    if se == 0.0:
        d = a.mean - b.mean
        return (d, d)
    df = (va + vb) ** 2 / (va**2 / (a.n - 1) + vb**2 / (b.n - 1))
    h = t975(max(1, int(df))) * se
    d = a.mean - b.mean
    return (d - h, d + h)
