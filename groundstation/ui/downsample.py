"""Min/max downsampling of a time series into column buckets.

A plot ``C`` dots wide cannot show more than ``C`` distinct x positions, so each column keeps only
the first, smallest, largest and last sample that fall into it: spikes survive (unlike decimation),
and the cost of drawing no longer depends on how many samples the window holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Buckets:
    """Per-column summary of a series; every array has one entry per non-empty column."""

    column: np.ndarray  # int64 column index, strictly increasing
    first: np.ndarray
    low: np.ndarray
    high: np.ndarray
    last: np.ndarray
    t_first: np.ndarray  # x of the first and last sample in the column (for gap detection)
    t_last: np.ndarray

    def __len__(self) -> int:
        return len(self.column)


def columns_of(x: np.ndarray, x0: float, x1: float, n_columns: int) -> np.ndarray:
    """Column index (0 … n_columns-1) of each x in [x0, x1]; values outside are clipped."""
    span = x1 - x0
    if span <= 0 or n_columns <= 0:
        return np.zeros(len(x), dtype=np.int64)
    col = np.floor((np.asarray(x, dtype=np.float64) - x0) * (n_columns / span)).astype(np.int64)
    return np.clip(col, 0, n_columns - 1)


@dataclass(frozen=True)
class _Layout:
    """Which samples of ``x`` fall into which column: shared by every series on that axis."""

    x: np.ndarray
    key: tuple[float, float, int]
    keep: np.ndarray | None  # samples inside [x0, x1], None for all of them
    starts: np.ndarray
    ends: np.ndarray
    column: np.ndarray
    t_first: np.ndarray
    t_last: np.ndarray


_LAYOUTS: list[_Layout] = []  # the last few (the dashboard's plots share two time axes)
_KEEP_LAYOUTS = 4


def _layout(x: np.ndarray, x0: float, x1: float, n_columns: int) -> _Layout:
    key = (x0, x1, n_columns)
    for layout in _LAYOUTS:
        if layout.x is x and layout.key == key:  # (the same array object: its samples)
            return layout
    inside = (x >= x0) & (x <= x1)
    keep = None if inside.all() else inside
    xs = x if keep is None else x[keep]
    col = columns_of(xs, x0, x1, n_columns)
    if len(col):
        starts = np.concatenate(([0], np.flatnonzero(np.diff(col)) + 1))
        ends = np.concatenate((starts[1:], [len(col)])) - 1
    else:
        starts = ends = np.zeros(0, dtype=np.int64)
    layout = _Layout(x, key, keep, starts, ends, col[starts], xs[starts], xs[ends])
    _LAYOUTS.insert(0, layout)
    del _LAYOUTS[_KEEP_LAYOUTS:]
    return layout


def _empty() -> Buckets:
    empty_i = np.zeros(0, dtype=np.int64)
    empty_f = np.zeros(0, dtype=np.float64)
    return Buckets(empty_i, empty_f, empty_f, empty_f, empty_f, empty_f, empty_f)


def min_max_buckets(x: np.ndarray, y: np.ndarray, x0: float, x1: float,
                    n_columns: int) -> Buckets:
    """Bucket the samples ``(x, y)`` (x ascending) into ``n_columns`` columns over [x0, x1].

    NaNs in ``y`` (a sample without a value) are dropped first. Series on one time axis (the
    same ``x`` array) share the work of finding their columns.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if np.isnan(y).any():  # its own columns: the samples kept depend on y
        keep = ~np.isnan(y)
        x, y = x[keep], y[keep]
    if len(x) == 0:
        return _empty()
    layout = _layout(x, x0, x1, n_columns)
    if layout.keep is not None:
        y = y[layout.keep]
    if len(y) == 0:
        return _empty()
    starts = layout.starts
    return Buckets(
        column=layout.column,
        first=y[starts],
        low=np.minimum.reduceat(y, starts),
        high=np.maximum.reduceat(y, starts),
        last=y[layout.ends],
        t_first=layout.t_first,
        t_last=layout.t_last,
    )
